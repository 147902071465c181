//! NMEA 0183 checksum: XOR of every byte between `$`/`!` and `*`, as two upper-case hex digits.

/// `cs = b₁ ⊕ b₂ ⊕ … ⊕ bₙ` over the sentence body (the bytes after `$`, before `*`).
pub fn xor_checksum(body: &[u8]) -> u8 {
    body.iter().fold(0u8, |acc, b| acc ^ b)
}

/// Parses two hex digits (either case).
pub fn parse_hex_pair(hi: u8, lo: u8) -> Option<u8> {
    let nib = |c: u8| match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'A'..=b'F' => Some(c - b'A' + 10),
        b'a'..=b'f' => Some(c - b'a' + 10),
        _ => None,
    };
    Some((nib(hi)? << 4) | nib(lo)?)
}

/// Upper-case hex digits of `cs`.
pub fn hex_pair(cs: u8) -> [u8; 2] {
    const HEX: &[u8; 16] = b"0123456789ABCDEF";
    [HEX[(cs >> 4) as usize], HEX[(cs & 0x0f) as usize]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_sentence_checksum() {
        // From a real receiver log (ac12.log): *7D.
        let body = b"GPGGA,193221.00,2037.72792,N,08704.08478,W,1,04,1.7,-30.40,M,-13.9,M,,";
        assert_eq!(xor_checksum(body), 0x7D);
        assert_eq!(hex_pair(0x7D), *b"7D");
    }

    #[test]
    fn hex_round_trip() {
        for cs in 0..=255u8 {
            let [h, l] = hex_pair(cs);
            assert_eq!(parse_hex_pair(h, l), Some(cs));
            assert_eq!(
                parse_hex_pair(h.to_ascii_lowercase(), l.to_ascii_lowercase()),
                Some(cs)
            );
        }
        assert_eq!(parse_hex_pair(b'G', b'0'), None);
    }
}
