//! The `.omm` container: round trips, and every kind of corruption is an error, never a panic.

use ommscope::micromap::container::{self, ContainerError};
use ommscope::micromap::index::Level;
use ommscope::micromap::micromaps::{Micromaps, MicromapsBuilder, OmmIndex};
use ommscope::micromap::raw::RawMicromap;
use ommscope::micromap::state::{Format, OpacityState, SpecialIndex};

fn sample() -> Micromaps {
    let mut b = MicromapsBuilder::new();
    let l2 = Level::new(2).unwrap();
    let l3 = Level::new(3).unwrap();
    let mixed: Vec<OpacityState> = (0..16)
        .map(|i| OpacityState::from_bits((i * 7 % 4) as u8).unwrap())
        .collect();
    let mixed3: Vec<OpacityState> = (0..64)
        .map(|i| OpacityState::from_bits((i % 3) as u8).unwrap())
        .collect();
    b.add(
        10,
        l2,
        &RawMicromap::from_states(&mixed, l2, Format::FourState).unwrap(),
    );
    b.add(
        11,
        l2,
        &RawMicromap::from_states(&[OpacityState::Opaque; 16], l2, Format::FourState).unwrap(),
    );
    b.add(
        12,
        l2,
        &RawMicromap::from_states(&mixed, l2, Format::FourState).unwrap(),
    );
    b.add(
        13,
        l3,
        &RawMicromap::from_states(&mixed3, l3, Format::FourState).unwrap(),
    );
    b.add(
        14,
        l3,
        &RawMicromap::from_states(
            &[OpacityState::UnknownTransparent; 64],
            l3,
            Format::FourState,
        )
        .unwrap(),
    );
    b.finish()
}

#[test]
fn builder_deduplicates_and_makes_special_indices() {
    let m = sample();
    assert_eq!(m.maps.len(), 2, "two distinct non-uniform maps");
    assert_eq!(m.entries.len(), 5);
    assert_eq!(m.entries[0].index, OmmIndex::Map(0));
    assert_eq!(
        m.entries[1].index,
        OmmIndex::Special(SpecialIndex(OpacityState::Opaque))
    );
    assert_eq!(
        m.entries[2].index,
        OmmIndex::Map(0),
        "identical states reuse map 0"
    );
    assert_eq!(m.entries[3].index, OmmIndex::Map(1));
    assert_eq!(m.entries[4].index.value(), -3);
    assert_eq!(m.raw_bytes(), 4 + 16);
    assert_eq!(m.raw_bytes_without_reuse(), 4 + 4 + 16);
}

#[test]
fn round_trip() {
    let m = sample();
    let bytes = container::encode(&m);
    assert_eq!(&bytes[..8], b"OMMSCOPE");
    assert_eq!(container::decode(&bytes).unwrap(), m);
    let empty = Micromaps::default();
    assert_eq!(
        container::decode(&container::encode(&empty)).unwrap(),
        empty
    );
}

#[test]
fn truncation_and_trailing_bytes_are_errors() {
    let bytes = container::encode(&sample());
    for len in 0..bytes.len() {
        let err = container::decode(&bytes[..len]).unwrap_err();
        assert!(
            matches!(
                err,
                ContainerError::Truncated { .. }
                    | ContainerError::BadMagic
                    | ContainerError::BadChecksum { .. }
            ),
            "prefix of {len} bytes: {err}"
        );
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(matches!(
        container::decode(&longer),
        Err(ContainerError::TrailingBytes { extra: 1 })
    ));
}

#[test]
fn every_flipped_byte_is_detected() {
    let bytes = container::encode(&sample());
    for at in 0..bytes.len() {
        for bit in [0x01u8, 0x80] {
            let mut b = bytes.clone();
            b[at] ^= bit;
            assert!(
                container::decode(&b).is_err(),
                "flip of bit {bit:#x} at byte {at} went unnoticed"
            );
        }
    }
}

/// Re-signs a tampered container so that the checks behind the checksum are reached.
fn resign(mut b: Vec<u8>) -> Vec<u8> {
    let body = b.len() - 4;
    let crc = crc32fast::hash(&b[..body]);
    b[body..].copy_from_slice(&crc.to_le_bytes());
    b
}

#[test]
fn wrong_fields_behind_a_valid_checksum_are_named() {
    let bytes = container::encode(&sample());
    let decode = |b: Vec<u8>| container::decode(&resign(b)).unwrap_err().to_string();
    let mut b = bytes.clone();
    b[8] = 2;
    assert!(decode(b).contains("version 2"));
    let mut b = bytes.clone();
    b[32] = 13; // map 0 level
    assert!(decode(b).contains("map 0"));
    let mut b = bytes.clone();
    b[33] = 3; // map 0 format
    assert!(decode(b).contains("neither 1"));
    let mut b = bytes.clone();
    b[32 + 8..32 + 16].copy_from_slice(&u64::MAX.to_le_bytes()); // map 0 offset
    assert!(decode(b).contains("past the"));
    let entries = 32 + 16 * 2;
    let mut b = bytes.clone();
    b[entries + 4..entries + 8].copy_from_slice(&7i32.to_le_bytes());
    assert!(decode(b).contains("refers to map 7"));
    let mut b = bytes.clone();
    b[entries + 4..entries + 8].copy_from_slice(&(-5i32).to_le_bytes());
    assert!(decode(b).contains("special index"));
    let mut b = bytes.clone();
    b[entries + 8] = 3; // entry 0's level differs from its map's
    assert!(decode(b).contains("level"));
    let mut b = bytes;
    b[16..20].copy_from_slice(&u32::MAX.to_le_bytes()); // absurd entry count
    assert!(decode(b).contains("truncated"));
}
