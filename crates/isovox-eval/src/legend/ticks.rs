//! "Nice" tick values for a colour legend and their compact labels.
//!
//! A tick step is `1`, `2` or `5` times a power of ten, the largest one that puts 4 to 7 ticks
//! in the range; where none does (a range like [0, 1.4]: step 0.2 gives 8 ticks, 0.5 gives 3),
//! `2.5` times a power of ten. Ticks are kept as an integer times a power of ten, so that the
//! labels are exact decimals (`0.3`, not `0.30000000000000004`) and zero is `0`, never `-0`.

use std::ops::RangeInclusive;

/// One tick: its value and its label.
#[derive(Clone, Debug, PartialEq)]
pub struct Tick {
    pub value: f64,
    pub label: String,
}

/// How many ticks a legend aims for.
pub const TICK_COUNT: RangeInclusive<i64> = 4..=7;

/// The step mantissas, in order of preference, each with the power of ten it is written with
/// (2.5 is 25 tenths).
const PREFERRED: [(i64, i32); 3] = [(5, 0), (2, 0), (1, 0)];
const FALLBACK: [(i64, i32); 1] = [(25, -1)];

/// Beyond this many steps from zero, `value / step` no longer resolves a tick in f64.
const MAX_STEPS_FROM_ZERO: f64 = 1e15;

/// A tick step `mantissa * 10^exponent`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Step {
    mantissa: i64,
    exponent: i32,
}

impl Step {
    fn value(self) -> f64 {
        scaled(self.mantissa, self.exponent)
    }

    /// The indices `k` of the ticks `k * step` in `[lo, hi]`, if `value / step` resolves them.
    /// A tick within 1e-9 steps outside the range counts (the ends' own rounding).
    fn indices(self, lo: f64, hi: f64) -> Option<RangeInclusive<i64>> {
        let s = self.value();
        if !(s.is_finite() && s > 0.0) {
            return None;
        }
        let (a, b) = (lo / s, hi / s);
        if !(a.abs() < MAX_STEPS_FROM_ZERO && b.abs() < MAX_STEPS_FROM_ZERO) {
            return None;
        }
        Some((a - 1e-9).ceil() as i64..=(b + 1e-9).floor() as i64)
    }

    fn count(self, lo: f64, hi: f64) -> Option<i64> {
        self.indices(lo, hi).map(|k| k.end() - k.start() + 1)
    }
}

/// `n * 10^e`, correctly rounded where `10^|e|` is exact in f64 (`|e| <= 22`).
fn scaled(n: i64, e: i32) -> f64 {
    if e >= 0 {
        n as f64 * 10f64.powi(e)
    } else {
        n as f64 / 10f64.powi(-e)
    }
}

/// The ticks of the range between `a` and `b` (either order), 4 to 7 of them at a nice step,
/// ascending. A range too narrow for its magnitude to tell ticks apart (or empty) has one tick,
/// at its middle; a non-finite one has none.
pub fn nice_ticks(a: f64, b: f64) -> Vec<Tick> {
    if !(a.is_finite() && b.is_finite()) {
        return Vec::new();
    }
    let (lo, hi) = (a.min(b), a.max(b));
    let mid = 0.5 * lo + 0.5 * hi;
    let Some(step) = choose_step(lo, hi) else {
        return vec![Tick {
            value: mid,
            label: general_label(mid),
        }];
    };
    let Some(k) = step.indices(lo, hi) else {
        return Vec::new();
    };
    let ns: Vec<i64> = k.map(|k| k * step.mantissa).collect();
    let fixed = fixed_notation(&ns, step.exponent);
    ns.iter()
        .map(|&n| Tick {
            value: scaled(n, step.exponent),
            label: decimal_label(n, step.exponent, fixed),
        })
        .collect()
}

/// The largest preferred step with 4 to 7 ticks, else the largest fallback one, else the step
/// whose count comes nearest; `None` where the range cannot hold ticks apart.
fn choose_step(lo: f64, hi: f64) -> Option<Step> {
    // Halves, so that a range like [-1e308, 1e308] has a finite width.
    let half_width = 0.5 * hi - 0.5 * lo;
    let scale = lo.abs().max(hi.abs());
    if half_width <= 0.0 || 2.0 * half_width <= 1e-13 * scale {
        return None;
    }
    let e0 = (half_width.log10() + std::f64::consts::LOG10_2).floor() as i32;
    // Largest first: exponents down from e0 + 1, mantissas down from 5.
    let steps = |mantissas: &'static [(i64, i32)]| {
        (e0 - 2..=e0 + 1).rev().flat_map(move |e| {
            mantissas.iter().map(move |&(m, shift)| Step {
                mantissa: m,
                exponent: e + shift,
            })
        })
    };
    let in_range = |s: &Step| s.count(lo, hi).is_some_and(|c| TICK_COUNT.contains(&c));
    steps(&PREFERRED)
        .find(in_range)
        .or_else(|| steps(&FALLBACK).find(in_range))
        .or_else(|| {
            steps(&PREFERRED).min_by_key(|s| {
                let c = s.count(lo, hi).unwrap_or(i64::MAX / 2);
                (c - c.clamp(*TICK_COUNT.start(), *TICK_COUNT.end())).abs()
            })
        })
        .filter(|s| s.count(lo, hi).is_some_and(|c| c > 0))
}

/// Whether the ticks `n * 10^e` read best as plain decimals: their largest magnitude is
/// between 1e-3 and 1e5 (exclusive), else they are written `2.5e5`.
fn fixed_notation(ns: &[i64], e: i32) -> bool {
    let largest = ns.iter().map(|n| n.unsigned_abs()).max().unwrap_or(0);
    if largest == 0 {
        return true;
    }
    let magnitude = e + largest.to_string().len() as i32 - 1;
    (-3..=4).contains(&magnitude)
}

/// `n * 10^e` exactly, as a plain decimal (`fixed`) or as `M.MMMeX`, without trailing zeros.
fn decimal_label(n: i64, e: i32, fixed: bool) -> String {
    if n == 0 {
        return "0".into();
    }
    let sign = if n < 0 { "-" } else { "" };
    let digits = n.unsigned_abs().to_string();
    let body = if fixed {
        fixed_digits(&digits, e)
    } else {
        let kept = digits.trim_end_matches('0');
        let (first, rest) = kept.split_at(1);
        let exponent = e + digits.len() as i32 - 1;
        let point = if rest.is_empty() { "" } else { "." };
        format!("{first}{point}{rest}e{exponent}")
    };
    format!("{sign}{body}")
}

/// The digits of an integer times `10^e` with the decimal point placed, trailing zeros dropped.
fn fixed_digits(digits: &str, e: i32) -> String {
    if e >= 0 {
        return format!("{digits}{}", "0".repeat(e as usize));
    }
    let decimals = (-e) as usize;
    let padded = format!("{digits:0>width$}", width = decimals + 1);
    let (int, frac) = padded.split_at(padded.len() - decimals);
    let frac = frac.trim_end_matches('0');
    if frac.is_empty() {
        int.to_string()
    } else {
        format!("{int}.{frac}")
    }
}

/// A single value in the shortest form that reads it back (`0.1`, `1.5e-7`), `0` for zero.
pub(crate) fn general_label(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(a: f64, b: f64) -> Vec<String> {
        nice_ticks(a, b).into_iter().map(|t| t.label).collect()
    }

    fn values(a: f64, b: f64) -> Vec<f64> {
        nice_ticks(a, b).into_iter().map(|t| t.value).collect()
    }

    #[test]
    fn unit_and_field_ranges() {
        assert_eq!(values(0.0, 1.0), [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
        assert_eq!(labels(0.0, 1.0), ["0", "0.2", "0.4", "0.6", "0.8", "1"]);
        assert_eq!(labels(6.0405, 104.43), ["20", "40", "60", "80", "100"]);
        assert_eq!(
            labels(0.0, 2.6e5),
            ["0", "5e4", "1e5", "1.5e5", "2e5", "2.5e5"]
        );
        assert_eq!(values(0.0, 2.6e5)[5], 2.5e5);
    }

    #[test]
    fn negative_ranges() {
        assert_eq!(labels(-1.0, 1.0), ["-1", "-0.5", "0", "0.5", "1"]);
        assert_eq!(values(-1.0, 1.0), [-1.0, -0.5, 0.0, 0.5, 1.0]);
        assert_eq!(
            labels(-370.0, -20.0),
            ["-350", "-300", "-250", "-200", "-150", "-100", "-50"]
        );
    }

    #[test]
    fn the_fallback_step_is_two_and_a_half() {
        assert_eq!(labels(0.0, 1.4), ["0", "0.25", "0.5", "0.75", "1", "1.25"]);
    }

    #[test]
    fn tiny_ranges_keep_their_digits() {
        assert_eq!(
            labels(0.0, 1e-9),
            ["0", "2e-10", "4e-10", "6e-10", "8e-10", "1e-9"]
        );
        assert_eq!(
            labels(1.0, 1.0 + 1e-9),
            [
                "1",
                "1.0000000002",
                "1.0000000004",
                "1.0000000006",
                "1.0000000008",
                "1.000000001"
            ]
        );
        let v = values(1.0, 1.0 + 1e-9);
        assert!(v.windows(2).all(|w| w[1] > w[0]), "{v:?}");
    }

    #[test]
    fn reversed_degenerate_and_non_finite_ranges() {
        assert_eq!(nice_ticks(1.0, 0.0), nice_ticks(0.0, 1.0));
        assert_eq!(labels(3.5, 3.5), ["3.5"]);
        assert_eq!(labels(0.0, 0.0), ["0"]);
        assert_eq!(labels(-2e-7, -2e-7), ["-2e-7"]);
        assert!(nice_ticks(f64::NAN, 1.0).is_empty());
        assert!(nice_ticks(0.0, f64::INFINITY).is_empty());
        let huge = nice_ticks(-1e308, 1e308);
        assert!(
            TICK_COUNT.contains(&(huge.len() as i64)) && huge.iter().all(|t| t.value.is_finite()),
            "{huge:?}"
        );
        assert_eq!(huge[0].label, "-1e308");
    }

    #[test]
    fn every_range_gets_four_to_seven_ticks_inside_it() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..20_000 {
            let lo = 20.0 * next() - 10.0;
            let width = 10f64.powf(12.0 * next() - 6.0);
            let ticks = nice_ticks(lo, lo + width);
            let n = ticks.len() as i64;
            assert!(TICK_COUNT.contains(&n), "[{lo}, {}]: {ticks:?}", lo + width);
            let slack = 1e-8 * width;
            for t in &ticks {
                assert!(t.value >= lo - slack && t.value <= lo + width + slack);
                assert!(!t.label.starts_with("-0") || t.label.starts_with("-0."));
                assert!(t.label != "-0");
            }
        }
    }
}
