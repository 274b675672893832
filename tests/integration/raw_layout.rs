//! The packed raw layout (Vulkan: state i at bits [i*b, i*b + b), little-endian within bytes),
//! the states and the special indices, against a naive bit-by-bit oracle.

use ommscope::micromap::index::Level;
use ommscope::micromap::raw::{RawError, RawMicromap};
use ommscope::micromap::state::{Format, OpacityState, SpecialIndex};
use proptest::prelude::*;

fn states_for(format: Format) -> impl Strategy<Value = OpacityState> {
    let top = match format {
        Format::TwoState => 1u8,
        Format::FourState => 3,
    };
    (0..=top).prop_map(|b| OpacityState::from_bits(b).unwrap())
}

/// Bit `k` of the array, read one bit at a time.
fn bit(bytes: &[u8], k: usize) -> u8 {
    (bytes[k / 8] >> (k % 8)) & 1
}

fn check_layout(states: &[OpacityState], level: Level, format: Format) {
    let raw = RawMicromap::from_states(states, level, format).unwrap();
    let b = format.bits_per_state() as usize;
    assert_eq!(raw.as_bytes().len(), (states.len() * b).div_ceil(8));
    for (i, s) in states.iter().enumerate() {
        let mut value = 0u8;
        for j in 0..b {
            value |= bit(raw.as_bytes(), i * b + j) << j;
        }
        assert_eq!(value, s.bits(), "state {i}");
        assert_eq!(raw.get(i as u32), Some(*s));
    }
    // Padding bits past the last state are zero.
    for k in states.len() * b..raw.as_bytes().len() * 8 {
        assert_eq!(bit(raw.as_bytes(), k), 0);
    }
    assert_eq!(raw.get(states.len() as u32), None);
    assert_eq!(raw.states(), states);
    let again = RawMicromap::from_bytes(raw.as_bytes().to_vec(), level, format).unwrap();
    assert_eq!(again, raw);
}

proptest! {
    #[test]
    fn four_state_layout(level in 0u32..=5, seed in any::<u64>()) {
        let level = Level::new(level).unwrap();
        let n = level.micro_triangle_count() as usize;
        let states: Vec<_> = (0..n).map(|i| OpacityState::from_bits(((seed >> (i % 63)) as u8 ^ i as u8) & 3).unwrap()).collect();
        check_layout(&states, level, Format::FourState);
    }

    #[test]
    fn two_state_layout(states in proptest::collection::vec(states_for(Format::TwoState), 256)) {
        check_layout(&states, Level::new(4).unwrap(), Format::TwoState);
        check_layout(&states[..64], Level::new(3).unwrap(), Format::TwoState);
        check_layout(&states[..1], Level::new(0).unwrap(), Format::TwoState);
    }
}

#[test]
fn a_known_byte_pattern() {
    use OpacityState::*;
    // Level 1, 4-state: states 0..3 = T, O, UT, UO → bits 00 01 10 11 from the lowest.
    let raw = RawMicromap::from_states(
        &[Transparent, Opaque, UnknownTransparent, UnknownOpaque],
        Level::new(1).unwrap(),
        Format::FourState,
    )
    .unwrap();
    assert_eq!(raw.as_bytes(), &[0b11_10_01_00]);
    let raw2 = RawMicromap::from_states(
        &[Opaque, Transparent, Opaque, Opaque],
        Level::new(1).unwrap(),
        Format::TwoState,
    )
    .unwrap();
    assert_eq!(raw2.as_bytes(), &[0b1101]);
}

#[test]
fn wrong_lengths_and_states_are_errors() {
    let l2 = Level::new(2).unwrap();
    let err =
        RawMicromap::from_states(&[OpacityState::Opaque; 15], l2, Format::FourState).unwrap_err();
    assert_eq!(
        err,
        RawError::WrongLength {
            level: 2,
            expected: 16,
            got: 15
        }
    );
    let mut states = vec![OpacityState::Opaque; 16];
    states[7] = OpacityState::UnknownOpaque;
    let err = RawMicromap::from_states(&states, l2, Format::TwoState).unwrap_err();
    assert_eq!(
        err,
        RawError::StateNotInFormat {
            index: 7,
            state: OpacityState::UnknownOpaque
        }
    );
    assert!(err.to_string().contains("2-state"));
    assert!(RawMicromap::from_bytes(vec![0; 3], l2, Format::FourState).is_err());
    assert_eq!(
        RawMicromap::byte_len(Level::MAX, Format::FourState),
        4 << 20
    );
    assert_eq!(RawMicromap::byte_len(Level::MAX, Format::TwoState), 2 << 20);
    assert_eq!(
        RawMicromap::byte_len(Level::new(0).unwrap(), Format::TwoState),
        1
    );
}

#[test]
fn special_indices_and_state_sides() {
    let values: Vec<i32> = OpacityState::ALL
        .iter()
        .map(|&s| SpecialIndex(s).value())
        .collect();
    assert_eq!(values, [-1, -2, -3, -4]);
    for s in OpacityState::ALL {
        assert_eq!(
            SpecialIndex::from_value(SpecialIndex(s).value()),
            Some(SpecialIndex(s))
        );
        assert_eq!(s.to_two_state().bits(), s.bits() & 1);
        assert_eq!(OpacityState::from_digit(s.digit()), Some(s));
    }
    assert_eq!(SpecialIndex::from_value(0), None);
    assert_eq!(SpecialIndex::from_value(-5), None);
    assert!(OpacityState::Opaque.is_known() && !OpacityState::UnknownTransparent.is_known());
    assert_eq!(OpacityState::from_bits(4), None);
    assert_eq!(OpacityState::from_digit('4'), None);
}
