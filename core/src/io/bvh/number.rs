//! The numbers of BVH frame lines, scanned from bytes: the values `str::parse::<f32>` gives,
//! without its general algorithm for the numbers mocap files hold.

/// Exact powers of ten in `f64` (10^22 is the largest that is).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20,
    1e21, 1e22,
];

/// Powers of ten that are exact in `f32` (5^10 < 2^24).
const POW10_F32: [f32; 11] = [1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10];

/// The largest integer up to which every integer is exact in `f64`.
const EXACT_F64: u64 = 1 << 53;

/// A whole token read as the frame lines read it: the fast path, else the standard parser.
#[cfg(test)]
pub(super) fn number(tok: &str) -> Option<f32> {
    match scan_number(tok.as_bytes()) {
        Some((v, n)) if n == tok.len() => Some(v),
        _ => tok.parse().ok(),
    }
}

/// The number at the start of `b` and the bytes it takes, as `str::parse::<f32>` reads it but
/// without its general algorithm, for the numbers mocap files hold: an optional sign, digits
/// with an optional point, an optional exponent; the digits as an integer `m` below 2^53 and at
/// most 8 decimals after the exponent is applied. Such a number is `m / 10^k` (or `m · 10^k`)
/// rounded once in `f64`, exactly the nearest `f64`, and no such decimal lies within `f64`'s
/// rounding of a halfway point between two `f32`s unless it is one (that needs `10^k > 2^28`),
/// so rounding the `f64` to `f32` gives the correctly rounded `f32`: the value the standard
/// parser gives. Anything else (more digits, `inf`, `nan`) is `None`: the caller hands the token
/// to the standard parser. The result is always finite.
#[inline]
pub(super) fn scan_number(b: &[u8]) -> Option<(f32, usize)> {
    let (negative, mut i) = match b.first() {
        Some(b'-') => (true, 1),
        Some(b'+') => (false, 1),
        _ => (false, 0),
    };
    let (mut m, mut digits) = (0u64, 0u32);
    let mut point = None;
    while let Some(&c) = b.get(i) {
        let d = c.wrapping_sub(b'0');
        if d < 10 {
            m = m.wrapping_mul(10).wrapping_add(u64::from(d));
            digits += 1;
        } else if c == b'.' && point.is_none() {
            point = Some(digits);
        } else {
            break;
        }
        i += 1;
    }
    // Past 19 digits the integer may have wrapped; past 2^53 it is not exact in `f64`.
    if digits == 0 || digits > 19 || m >= EXACT_F64 {
        return None;
    }
    let mut exp10 = point.map_or(0, |p| p as i32 - digits as i32);
    if let Some(b'e' | b'E') = b.get(i) {
        i += 1;
        let sign = match b.get(i) {
            Some(b'-') => {
                i += 1;
                -1
            }
            Some(b'+') => {
                i += 1;
                1
            }
            _ => 1,
        };
        let (mut e, mut exp_digits) = (0i32, 0);
        while let Some(&c) = b.get(i) {
            let d = c.wrapping_sub(b'0');
            if d >= 10 {
                break;
            }
            if exp_digits > 4 {
                return None;
            }
            e = e * 10 + i32::from(d);
            exp_digits += 1;
            i += 1;
        }
        if exp_digits == 0 {
            return None;
        }
        exp10 += sign * e;
    }
    // Clinger's fast path in `f32`: an integer below 2^24 and a power of ten up to 10^10 are
    // both exact in `f32`, so one `f32` operation rounds the decimal correctly.
    if m < 1 << 24 && (-10..=10).contains(&exp10) {
        let (m, p) = (m as f32, POW10_F32[exp10.unsigned_abs() as usize]);
        let v = if exp10 >= 0 { m * p } else { m / p };
        return Some((if negative { -v } else { v }, i));
    }
    if !(-8..=22).contains(&exp10) {
        return None;
    }
    let m = m as f64;
    let v = if exp10 >= 0 { m * POW10[exp10 as usize] } else { m / POW10[(-exp10) as usize] };
    // Exact unless the product passes 2^53, where the standard parser decides.
    if exp10 > 0 && v >= EXACT_F64 as f64 {
        return None;
    }
    let v = v as f32;
    Some((if negative { -v } else { v }, i))
}

#[cfg(test)]
mod tests {
    use super::number;

    /// The scanner reads every token exactly as `str::parse::<f32>` does: mocap-style numbers
    /// (fast path) and anything else (handed on).
    #[test]
    fn numbers_read_as_the_standard_parser_reads_them() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut toks: Vec<String> = [
            "0",
            "-0",
            "+1",
            "1.",
            ".5",
            "-.5",
            "00012.50",
            "1e3",
            "1E-3",
            "2.5e+2",
            "1e",
            "e5",
            "-",
            "+",
            ".",
            "inf",
            "-inf",
            "NaN",
            "1.2.3",
            "12a",
            "0x10",
            "3.4028235e38",
            "1e39",
            "1e-45",
            "123456789012345678",
            "0.000000001",
            "99999999999999.9",
            "1_0",
            "١",
        ]
        .iter()
        .map(|s| (*s).to_string())
        .collect();
        for _ in 0..200_000 {
            let r = next();
            let int = (r % 100_000) as i64 - 50_000;
            let decimals = ((r >> 20) % 10) as usize;
            let frac = (r >> 24) % 10u64.pow(decimals as u32);
            toks.push(if decimals == 0 { format!("{int}") } else { format!("{int}.{frac:0decimals$}") });
            toks.push(format!("{}", f32::from_bits((r >> 32) as u32 & 0x7f7f_ffff)));
            toks.push(format!("{:e}", f32::from_bits((r >> 16) as u32 & 0x4fff_ffff)));
        }
        for t in &toks {
            let want = t.parse::<f32>().ok();
            let got = number(t);
            assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits), "{t:?}: {got:?} against {want:?}");
        }
    }
}
