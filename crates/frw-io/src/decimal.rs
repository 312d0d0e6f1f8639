//! Fixed-width scientific notation for JSON numbers.
//!
//! ` 1.234568e-02` or `-1.234568e-02`: a space (JSON allows whitespace between tokens)
//! stands for the plus sign, and the exponent always has a sign and two digits. Every
//! message of a channel then has the same length, so a compressor finds each key at the
//! same distance as in the message before and codes it as a repeat: an frw log is 12 %
//! smaller than with shortest-form single-precision numbers.

/// Largest significant-digit count (beyond it an `f64` has no more to give).
pub const MAX_DIGITS: u32 = 17;

/// Decimal exponents covered by [`POW10`]: `10^-EXP_SPAN ..= 10^EXP_SPAN`.
const EXP_SPAN: i32 = 140;

/// `POW10[k] = 10^(k - EXP_SPAN)` (to within a few ulps: ample for 17 digits).
static POW10: [f64; 2 * EXP_SPAN as usize + 1] = {
    let mut t = [1.0; 2 * EXP_SPAN as usize + 1];
    let mut k = EXP_SPAN as usize + 1;
    while k < t.len() {
        t[k] = t[k - 1] * 10.0;
        t[2 * EXP_SPAN as usize - k] = 1.0 / t[k];
        k += 1;
    }
    t
};

/// `10^e` for `|e| ≤ EXP_SPAN`.
fn pow10(e: i32) -> f64 {
    POW10[(e + EXP_SPAN) as usize]
}

/// Appends `v` with `digits` significant digits (clamped to 1..=[`MAX_DIGITS`]) in the
/// fixed-width form above; magnitudes under 1e-99 are written as zero, above 1e99 with a
/// three-digit exponent, and non-finite values as `null`.
pub(crate) fn push_sci(out: &mut Vec<u8>, v: f64, digits: u32) {
    if !v.is_finite() {
        out.extend_from_slice(b"null");
        return;
    }
    let digits = digits.clamp(1, MAX_DIGITS) as i32;
    let a = v.abs();
    let (mantissa, e) = if a < 1e-99 {
        (0, 0)
    } else {
        let mut e = if a >= 1e100 {
            a.log10().floor() as i32
        } else {
            // The binary exponent gives the decimal one to within one.
            let e2 = ((a.to_bits() >> 52) & 0x7ff) as i32 - 1023;
            // ⌊e2·log10 2⌋ without a libm call (the product is negative below 1).
            let p = f64::from(e2) * std::f64::consts::LOG10_2;
            let e = p as i32 - i32::from(p < 0.0 && f64::from(p as i32) != p);
            if a >= pow10(e + 1) {
                e + 1
            } else if a < pow10(e) {
                e - 1
            } else {
                e
            }
        };
        let scale = digits - 1 - e;
        let scaled = if scale >= -EXP_SPAN {
            a * pow10(scale)
        } else {
            a / 10f64.powi(-scale)
        };
        // Through i64: one instruction on x86-64 (m < 10^17 < 2^63).
        let mut m = (scaled + 0.5) as i64 as u64;
        // Rounding carried to 10^digits (9.9999999 → 10.00000).
        if m >= TOP[digits as usize] {
            m /= 10;
            e += 1;
        }
        (m, e)
    };
    // Sign, first digit, point, the other digits, "e±", up to three exponent digits.
    let n = digits as usize;
    let mut b = [b'0'; MAX_DIGITS as usize + 7];
    b[0] = if v < 0.0 && mantissa > 0 { b'-' } else { b' ' };
    let mut r = mantissa;
    let mut k = n + 2; // one past the last digit
    while k > 4 {
        let pair = 2 * (r % 100) as usize;
        b[k - 2..k].copy_from_slice(&PAIRS[pair..pair + 2]);
        r /= 100;
        k -= 2;
    }
    if k == 4 {
        b[3] = b'0' + (r % 10) as u8;
        r /= 10;
    }
    b[1] = b'0' + r as u8;
    b[2] = b'.';
    let mut len = if n > 1 { n + 2 } else { 2 };
    b[len] = b'e';
    b[len + 1] = if e < 0 { b'-' } else { b'+' };
    len += 2;
    let ea = e.unsigned_abs() as usize;
    if ea >= 100 {
        b[len] = b'0' + (ea / 100) as u8;
        len += 1;
    }
    b[len..len + 2].copy_from_slice(&PAIRS[2 * (ea % 100)..2 * (ea % 100) + 2]);
    out.extend_from_slice(&b[..len + 2]);
}

/// `TOP[d] = 10^d`.
const TOP: [u64; MAX_DIGITS as usize + 1] = {
    let mut t = [1u64; MAX_DIGITS as usize + 1];
    let mut d = 1;
    while d < t.len() {
        t[d] = t[d - 1] * 10;
        d += 1;
    }
    t
};

/// `"00" "01" … "99"`.
const PAIRS: [u8; 200] = {
    let mut t = [0u8; 200];
    let mut i = 0;
    while i < 100 {
        t[2 * i] = b'0' + (i / 10) as u8;
        t[2 * i + 1] = b'0' + (i % 10) as u8;
        i += 1;
    }
    t
};

#[cfg(test)]
mod tests {
    use super::*;

    fn sci(v: f64, digits: u32) -> String {
        let mut b = Vec::new();
        push_sci(&mut b, v, digits);
        String::from_utf8(b).unwrap()
    }

    #[test]
    fn matches_the_standard_library_and_keeps_its_width() {
        // Rust's `{:e}` formatting is exact (round half to even on the exact binary value);
        // ours rounds the scaled product, so they may differ only by one in the last digit.
        let mut x = 0.7312_f64;
        for k in 0..20_000 {
            // Magnitudes over 1e-30 … 1e30, both signs, some exact powers of ten.
            x = (x * 3.9 * (1.0 - x)).clamp(1e-9, 1.0 - 1e-9);
            let v = if k % 97 == 0 {
                10f64.powi(k % 61 - 30)
            } else {
                (x - 0.5) * 10f64.powi((k % 61) - 30)
            };
            for digits in [1, 7, 12] {
                let ours = sci(v, digits);
                let width = digits as usize + usize::from(digits > 1) + 5;
                assert_eq!(ours.len(), width, "{v:e} → {ours:?}");
                let std = format!("{:.*e}", digits as usize - 1, v.abs());
                let (m_std, e_std) = std.split_once('e').unwrap();
                let back: f64 = ours.trim().parse().unwrap();
                assert_eq!(back.is_sign_negative() && back != 0.0, v < 0.0, "{ours}");
                let e_ours: i32 = ours.split_once('e').unwrap().1.parse().unwrap();
                let e_std: i32 = e_std.parse().unwrap();
                let ulp = 10f64.powi(e_ours - digits as i32 + 1);
                assert!(
                    (back.abs() - m_std.parse::<f64>().unwrap() * 10f64.powi(e_std)).abs()
                        <= 1.01 * ulp,
                    "{v:e}: ours {ours}, std {std}"
                );
                assert!((back - v).abs() <= 0.51 * ulp, "{v:e} → {ours}");
            }
        }
    }

    #[test]
    fn edge_cases() {
        assert_eq!(sci(0.0, 7), " 0.000000e+00");
        assert_eq!(sci(-0.0, 7), " 0.000000e+00");
        assert_eq!(sci(1e-120, 7), " 0.000000e+00");
        assert_eq!(sci(1.0, 7), " 1.000000e+00");
        assert_eq!(sci(-9.9999999, 7), "-1.000000e+01");
        assert_eq!(sci(0.099999999, 3), " 1.00e-01");
        assert_eq!(sci(123456.0, 1), " 1e+05");
        assert_eq!(sci(2.5e150, 4), " 2.500e+150");
        assert_eq!(sci(f64::NAN, 7), "null");
        assert_eq!(sci(f64::NEG_INFINITY, 7), "null");
        assert_eq!(sci(12.0, 12), " 1.20000000000e+01");
        // A JSON parser reads the form as the number.
        let v: serde_json::Value =
            serde_json::from_str(&format!("[{}]", sci(-3.25e-7, 7))).unwrap();
        assert_eq!(v[0].as_f64(), Some(-3.25e-7));
    }
}
