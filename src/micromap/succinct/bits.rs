//! A plain bit vector, and the small rank directory that the level-order layout adds to it.
//!
//! ## Bit order
//!
//! Bit `k` of a [`BitVec`] is bit `k % 64` of word `k / 64`, **LSB first**. A multi-bit field
//! written with [`BitVec::push_bits`] lies LSB first too: bit `j` of the value is bit `pos + j`
//! of the vector, so a field may straddle two words. The unused high bits of the last word
//! (the *padding*) are always zero in memory; [`BitVec::from_words`] clears whatever they held,
//! so garbage there never changes an answer.
//!
//! ## Rank directory ([`RankDirectory`])
//!
//! One `u64` entry per 256-bit block (four words), built when the vector is longer than one
//! word:
//!
//! ```text
//!  bit 63                         24 23      16 15       8 7        0
//!  +-------------------------------+----------+----------+----------+
//!  | ones before the block (40 b)  | ones in  | ones in  | ones in  |
//!  |                               | words 0-2| words 0-1| word 0   |
//!  +-------------------------------+----------+----------+----------+
//! ```
//!
//! `rank1(p)` = `entry >> 24` + the byte for word `p / 64 % 4` (zero for the block's first
//! word) + `popcount` of word `p / 64` below bit `p % 64`: one directory load, one word load,
//! one popcount, no loop. Space: 64 bits per 256 bits of the vector (25 %), none for vectors
//! of at most 64 bits (rank is then one masked popcount). The layout follows the
//! two-level directories of Jacobson and of Vigna's `rank9` (sux-rs), with a block of 256
//! bits so that the relative counts fit in bytes and the whole entry in one word.

use std::fmt;

use super::error::SuccinctError;

/// A growable bit vector, LSB first within `u64` words (see the module docs).
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct BitVec {
    words: Vec<u64>,
    len: usize,
}

impl BitVec {
    /// An empty vector.
    pub fn new() -> BitVec {
        BitVec::default()
    }

    /// An empty vector with room for `bits` bits.
    pub fn with_capacity(bits: usize) -> BitVec {
        BitVec {
            words: Vec::with_capacity(bits.div_ceil(64)),
            len: 0,
        }
    }

    /// Takes `len` bits from `words`, which must be exactly `ceil(len / 64)` words long. The
    /// padding bits past `len` are cleared. O(1).
    pub fn from_words(mut words: Vec<u64>, len: usize) -> Result<BitVec, SuccinctError> {
        let expected = len.div_ceil(64);
        if words.len() != expected {
            return Err(SuccinctError::WordCount {
                words: words.len(),
                len,
                expected,
            });
        }
        if !len.is_multiple_of(64)
            && let Some(last) = words.last_mut()
        {
            *last &= (1u64 << (len % 64)) - 1;
        }
        Ok(BitVec { words, len })
    }

    /// Parses a string of `'0'` and `'1'` characters, first character = bit 0; `None` on any
    /// other character.
    pub fn parse(text: &str) -> Option<BitVec> {
        let mut bits = BitVec::with_capacity(text.len());
        for c in text.chars() {
            match c {
                '0' => bits.push(false),
                '1' => bits.push(true),
                _ => return None,
            }
        }
        Some(bits)
    }

    /// Its length in bits.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether it holds no bits.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The words, padding bits zero.
    pub fn words(&self) -> &[u64] {
        &self.words
    }

    /// Appends one bit. Amortised O(1).
    #[inline]
    pub fn push(&mut self, bit: bool) {
        if self.len.is_multiple_of(64) {
            self.words.push(0);
        }
        if bit {
            self.words[self.len / 64] |= 1 << (self.len % 64);
        }
        self.len += 1;
    }

    /// Appends the low `width` bits of `value` (`width <= 64`), LSB first. Higher bits of
    /// `value` are ignored.
    pub fn push_bits(&mut self, value: u64, width: u32) {
        assert!(width <= 64, "a field is at most 64 bits wide");
        if width == 0 {
            return;
        }
        let value = if width == 64 {
            value
        } else {
            value & ((1u64 << width) - 1)
        };
        let offset = (self.len % 64) as u32;
        if offset == 0 {
            self.words.push(value);
        } else {
            let last = self.words.len() - 1;
            self.words[last] |= value << offset;
            if offset + width > 64 {
                self.words.push(value >> (64 - offset));
            }
        }
        self.len += width as usize;
    }

    /// Appends all bits of `other`.
    pub fn extend_from(&mut self, other: &BitVec) {
        for (k, &w) in other.words.iter().enumerate() {
            let width = (other.len - 64 * k).min(64) as u32;
            self.push_bits(w, width);
        }
    }

    /// Bit `pos`, or `None` past the end.
    pub fn get(&self, pos: usize) -> Option<bool> {
        (pos < self.len).then(|| self.bit(pos))
    }

    /// Bit `pos`; `pos < len` is the caller's contract (past the last word it panics, inside
    /// the padding it reads zero).
    #[inline]
    pub(crate) fn bit(&self, pos: usize) -> bool {
        (self.words[pos / 64] >> (pos % 64)) & 1 == 1
    }

    /// The `width`-bit field at `pos` (`width <= 64`), or `None` if it runs past the end.
    pub fn get_bits(&self, pos: usize, width: u32) -> Option<u64> {
        (width <= 64 && pos.checked_add(width as usize)? <= self.len)
            .then(|| self.bits_at(pos, width))
    }

    /// The `width`-bit field at `pos`; in bounds is the caller's contract. Two word loads at
    /// most.
    #[inline]
    pub(crate) fn bits_at(&self, pos: usize, width: u32) -> u64 {
        if width == 0 {
            return 0;
        }
        let word = pos / 64;
        let offset = (pos % 64) as u32;
        let mut value = self.words[word] >> offset;
        if offset + width > 64 {
            value |= self.words[word + 1] << (64 - offset);
        }
        if width == 64 {
            value
        } else {
            value & ((1u64 << width) - 1)
        }
    }

    /// Flips bit `pos` (`pos < len`).
    pub fn flip(&mut self, pos: usize) {
        assert!(pos < self.len, "bit {pos} is past the end ({})", self.len);
        self.words[pos / 64] ^= 1 << (pos % 64);
    }

    /// The first `len` bits (all of them if `len >= self.len()`).
    pub fn prefix(&self, len: usize) -> BitVec {
        let len = len.min(self.len);
        let words = self.words[..len.div_ceil(64)].to_vec();
        // Cannot fail: the word count matches by construction.
        BitVec::from_words(words, len).unwrap_or_default()
    }

    /// Bits `start..end` (clamped to the length) as a new vector. O((end - start) / 64).
    pub fn slice(&self, start: usize, end: usize) -> BitVec {
        let end = end.min(self.len);
        let start = start.min(end);
        let mut out = BitVec::with_capacity(end - start);
        let mut p = start;
        while p < end {
            let width = (end - p).min(64) as u32;
            out.push_bits(self.bits_at(p, width), width);
            p += width as usize;
        }
        out
    }

    /// The number of one bits in `start..end` (clamped to the length). O((end - start) / 64).
    pub fn count_ones_in(&self, start: usize, end: usize) -> usize {
        let end = end.min(self.len);
        let mut p = start.min(end);
        let mut ones = 0;
        while p < end {
            let width = (end - p).min(64) as u32;
            ones += self.bits_at(p, width).count_ones() as usize;
            p += width as usize;
        }
        ones
    }

    /// The number of one bits. O(len / 64).
    pub fn count_ones(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// The bits in order.
    pub fn iter(&self) -> impl Iterator<Item = bool> + '_ {
        (0..self.len).map(|k| self.bit(k))
    }
}

impl FromIterator<bool> for BitVec {
    fn from_iter<I: IntoIterator<Item = bool>>(iter: I) -> BitVec {
        let mut bits = BitVec::new();
        for b in iter {
            bits.push(b);
        }
        bits
    }
}

/// `0` and `1` characters, bit 0 first.
impl fmt::Display for BitVec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for b in self.iter() {
            f.write_str(if b { "1" } else { "0" })?;
        }
        Ok(())
    }
}

/// The rank directory over a [`BitVec`]: one `u64` per 256-bit block (layout in the module
/// docs), empty for vectors of at most 64 bits. 25 % of the vector's size.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct RankDirectory {
    entries: Vec<u64>,
}

impl RankDirectory {
    /// Bits covered by one entry.
    pub const BLOCK_BITS: usize = 256;

    /// Builds the directory of `bits`. O(len / 64).
    pub fn build(bits: &BitVec) -> RankDirectory {
        if bits.len() <= 64 {
            return RankDirectory::default();
        }
        let mut entries = Vec::with_capacity(bits.len().div_ceil(Self::BLOCK_BITS));
        let mut before = 0u64;
        for block in bits.words().chunks(4) {
            let mut entry = before << 24;
            let mut inside = 0u64;
            for (k, w) in block.iter().enumerate() {
                if k > 0 {
                    entry |= inside << (8 * (k - 1));
                }
                inside += w.count_ones() as u64;
            }
            entries.push(entry);
            before += inside;
        }
        RankDirectory { entries }
    }

    /// Takes stored entries; [`RankDirectory::check`] tells whether they fit a vector.
    pub fn from_entries(entries: Vec<u64>) -> RankDirectory {
        RankDirectory { entries }
    }

    /// The number of entries `build` makes for a vector of `len` bits.
    pub const fn entry_count(len: usize) -> usize {
        if len <= 64 {
            0
        } else {
            len.div_ceil(Self::BLOCK_BITS)
        }
    }

    /// Compares the entries with the ones `bits` gives: the first wrong entry is an error.
    pub fn check(&self, bits: &BitVec) -> Result<(), SuccinctError> {
        let expected = RankDirectory::build(bits);
        if self.entries.len() != expected.entries.len() {
            return Err(SuccinctError::DirectoryLength {
                got: self.entries.len(),
                expected: expected.entries.len(),
            });
        }
        for (block, (&stored, &wanted)) in self.entries.iter().zip(&expected.entries).enumerate() {
            if stored != wanted {
                return Err(SuccinctError::DirectoryMismatch {
                    block,
                    stored,
                    expected: wanted,
                });
            }
        }
        Ok(())
    }

    /// The entries.
    pub fn entries(&self) -> &[u64] {
        &self.entries
    }

    /// Its size: 64 bits per entry.
    pub fn bits(&self) -> u64 {
        64 * self.entries.len() as u64
    }

    /// The number of ones in `bits[0..pos)`, for `pos < bits.len()`, where `bits` is the
    /// vector the directory was built from. O(1): one entry, one word, one popcount.
    #[inline]
    pub fn rank1(&self, bits: &BitVec, pos: usize) -> usize {
        self.rank1_in_word(bits.words[pos / 64], pos)
    }

    /// [`RankDirectory::rank1`] when the caller already holds `word = bits.words()[pos / 64]`.
    #[inline]
    pub(crate) fn rank1_in_word(&self, word: u64, pos: usize) -> usize {
        let below = (word & ((1u64 << (pos % 64)) - 1)).count_ones() as usize;
        match self.entries.get(pos / Self::BLOCK_BITS) {
            Some(&entry) => {
                let inside = ((entry << 8) >> (8 * ((pos / 64) % 4))) & 0xff;
                (entry >> 24) as usize + inside as usize + below
            }
            None => below,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_straddle_words_and_padding_is_cleared() {
        let mut b = BitVec::new();
        b.push_bits(0b101, 3);
        b.push_bits(u64::MAX, 64);
        b.push_bits(0x2a, 7);
        assert_eq!(b.len(), 74);
        assert_eq!(b.bits_at(0, 3), 0b101);
        assert_eq!(b.bits_at(3, 64), u64::MAX);
        assert_eq!(b.bits_at(67, 7), 0x2a);
        let dirty = vec![b.words()[0], b.words()[1] | !0u64 << 10];
        let loaded = BitVec::from_words(dirty, 74).unwrap();
        assert_eq!(loaded, b);
        assert!(BitVec::from_words(vec![0; 3], 74).is_err());
    }

    #[test]
    fn rank_matches_a_naive_count_at_word_and_block_boundaries() {
        for len in [1usize, 63, 64, 65, 255, 256, 257, 511, 512, 513, 1000] {
            let bits: BitVec = (0..len).map(|k| (k * 7 + k / 3) % 5 < 2).collect();
            let dir = RankDirectory::build(&bits);
            assert_eq!(dir.entries().len(), RankDirectory::entry_count(len));
            let mut ones = 0;
            for p in 0..len {
                assert_eq!(dir.rank1(&bits, p), ones, "len {len} pos {p}");
                ones += bits.bit(p) as usize;
            }
            dir.check(&bits).unwrap();
        }
    }
}
