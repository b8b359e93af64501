//! Writing ISO 10303-21 (STEP) text: string and real literals and GlobalIds,
//! for the generated sites ([`crate::generate`]) and the progress written
//! back into a model ([`crate::progress`]).

use std::fmt::Write as _;

/// A STEP string literal (ISO 10303-21 escapes: `''`, `\\`, and `\X2\…\X0\`
/// for what is not printable ASCII).
pub fn text(s: &str) -> String {
    let mut out = String::from("'");
    for c in s.chars() {
        match c {
            '\'' => out.push_str("''"),
            '\\' => out.push_str("\\\\"),
            ' '..='~' => out.push(c),
            _ => {
                // \X2\ with UTF-16 code units, hex, upper case.
                let mut buf = [0u16; 2];
                out.push_str("\\X2\\");
                for u in c.encode_utf16(&mut buf) {
                    let _ = write!(out, "{u:04X}");
                }
                out.push_str("\\X0\\");
            }
        }
    }
    out.push('\'');
    out
}

/// A STEP real: always with a decimal point, no exponent for our magnitudes.
pub fn real(v: f64) -> String {
    let v = if v == 0.0 { 0.0 } else { v }; // no "-0."
    let mut s = format!("{v:.6}");
    while s.ends_with('0') {
        s.pop();
    }
    s
}

/// IFC's base-64 alphabet for GlobalIds.
const GUID_CHARS: &[u8; 64] =
    b"0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_$";

/// A 128-bit value as an IFC GlobalId (22 characters).
pub fn encode_guid(v: u128) -> String {
    let mut out = [0u8; 22];
    let mut n = v;
    for slot in out.iter_mut().rev() {
        *slot = GUID_CHARS[(n & 63) as usize];
        n >>= 6;
    }
    String::from_utf8(out.to_vec()).expect("ascii")
}

/// FNV-1a, 64 bits: stable across platforms and Rust versions.
pub fn fnv1a(seed: u64, bytes: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64 ^ seed;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A GlobalId made from `seed`: the same seed, the same id (a re-export of
/// the same work gives the same file).
pub fn guid_of(seed: &str) -> String {
    let hi = fnv1a(0, seed.as_bytes()) as u128;
    let lo = fnv1a(0x9e37_79b9_7f4a_7c15, seed.as_bytes()) as u128;
    encode_guid(hi << 64 | lo)
}
