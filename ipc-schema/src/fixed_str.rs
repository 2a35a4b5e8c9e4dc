//! A fixed-capacity UTF-8 string that can live in shared memory.
//!
//! iceoryx2's `StaticString` only accepts ASCII; ids are ASCII anyway, but fault reasons carry
//! values with units (µ, °) and must not be refused on the hard-timed path. `FixedStr` stores
//! bytes and a length, truncates on a character boundary instead of failing, and never allocates.

use iceoryx2::prelude::ZeroCopySend;

/// UTF-8 text of at most `N` bytes, stored inline.
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
pub struct FixedStr<const N: usize> {
    len: u32,
    bytes: [u8; N],
}

impl<const N: usize> FixedStr<N> {
    /// The empty string.
    pub const fn empty() -> Self {
        Self {
            len: 0,
            bytes: [0; N],
        }
    }

    /// `text`, cut at the last character boundary that fits. No allocation.
    pub fn new_truncated(text: &str) -> Self {
        let mut end = text.len().min(N);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let mut out = Self::empty();
        out.bytes[..end].copy_from_slice(&text.as_bytes()[..end]);
        out.len = end as u32;
        out
    }

    /// `text` if it fits, `None` otherwise.
    pub fn new(text: &str) -> Option<Self> {
        (text.len() <= N).then(|| Self::new_truncated(text))
    }

    /// The text. Invalid bytes (a corrupt sample) yield the valid prefix, never a panic.
    pub fn as_str(&self) -> &str {
        let len = (self.len as usize).min(N);
        match core::str::from_utf8(&self.bytes[..len]) {
            Ok(s) => s,
            Err(e) => {
                // SAFETY-free fallback: the prefix up to the first invalid byte is valid UTF-8.
                core::str::from_utf8(&self.bytes[..e.valid_up_to()]).unwrap_or("")
            }
        }
    }

    /// True when no text is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

impl<const N: usize> Default for FixedStr<N> {
    fn default() -> Self {
        Self::empty()
    }
}

impl<const N: usize> core::fmt::Debug for FixedStr<N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        core::fmt::Debug::fmt(self.as_str(), f)
    }
}

/// `write!` appends, cutting at the last character boundary that fits; it never fails and
/// never allocates, so reasons can be formatted on the hard-timed path.
impl<const N: usize> core::fmt::Write for FixedStr<N> {
    fn write_str(&mut self, text: &str) -> core::fmt::Result {
        let len = (self.len as usize).min(N);
        let mut end = text.len().min(N - len);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        self.bytes[len..len + end].copy_from_slice(&text.as_bytes()[..end]);
        self.len = (len + end) as u32;
        Ok(())
    }
}

impl<const N: usize> core::fmt::Display for FixedStr<N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncates_on_char_boundary() {
        let s = FixedStr::<5>::new_truncated("abcdµ");
        assert_eq!(s.as_str(), "abcd");
        assert_eq!(FixedStr::<6>::new_truncated("abcdµ").as_str(), "abcdµ");
        assert!(FixedStr::<3>::new("abcd").is_none());
    }

    #[test]
    fn corrupt_length_does_not_panic() {
        let mut s = FixedStr::<4>::new_truncated("ab");
        s.len = 1000;
        assert_eq!(s.as_str().len(), 4);
    }
}
