//! Whether a (max, +) rule is monotone, as the ordered schedule needs, and the spread of
//! its costs.

use crate::cell::Real;
use crate::error::CoreError;
use crate::kernel::TapWeight;
use crate::output::Output;
use crate::rule::MaxPlusRule;

pub(super) fn not_monotone(what: &'static str, value: f64) -> CoreError {
    CoreError::NotMonotone { what, value }
}

/// The smallest positive and the largest finite cost (−weight) over all taps except the centre.
pub(super) fn cost_range<T: Real>(rule: &MaxPlusRule<T>) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi: f64 = 0.0;
    let mut see = |w: T| {
        let c = -crate::Cell::to_f64(w);
        if c.is_finite() {
            hi = hi.max(c);
            if c > 0.0 {
                lo = lo.min(c);
            }
        }
    };
    for k in 0..rule.kernel.weights.len() {
        if rule.kernel.offsets.get(k).iter().all(|&o| o == 0) {
            continue;
        }
        rule.kernel.tap_values(k).for_each(&mut see);
    }
    (lo, hi)
}

/// Whether some non-centre tap has weight exactly 0 somewhere.
pub(super) fn has_zero_cost<T: Real>(rule: &MaxPlusRule<T>) -> bool {
    (0..rule.kernel.weights.len()).any(|k| {
        !rule.kernel.offsets.get(k).iter().all(|&o| o == 0)
            && rule.kernel.tap_values(k).any(|w| w == T::zero())
    })
}

pub(crate) fn check_monotone<T: Real>(rule: &MaxPlusRule<T>) -> Result<(), CoreError> {
    let abs = match rule.output() {
        Output::Identity => false,
        Output::Abs => true,
        _ => {
            return Err(not_monotone(
                "output function (only identity or abs)",
                f64::NAN,
            ));
        }
    };
    if let Some(gain) = &rule.gain {
        for &u in gain {
            let ok = u == T::zero() || u == T::one() || (abs && u == -T::one());
            if !ok {
                return Err(not_monotone(
                    "gain u (must be 0 or 1, or -1 with the abs output)",
                    crate::Cell::to_f64(u),
                ));
            }
        }
    }
    let centre = rule
        .kernel
        .offsets
        .centre()
        .ok_or_else(|| not_monotone("centre tap (missing)", f64::NAN))?;
    for k in 0..rule.kernel.weights.len() {
        let check = |w: T| {
            if k == centre {
                if w != T::zero() {
                    return Err(not_monotone(
                        "centre weight (must be 0)",
                        crate::Cell::to_f64(w),
                    ));
                }
            } else if w > T::zero() {
                return Err(not_monotone(
                    "weight (must be <= 0)",
                    crate::Cell::to_f64(w),
                ));
            }
            Ok(())
        };
        // A gated-off centre is a centre of weight −∞: values could fall there.
        if k == centre && matches!(rule.kernel.weights[k], TapWeight::Gated { .. }) {
            return Err(not_monotone("centre tap (gated)", f64::NAN));
        }
        rule.kernel.tap_values(k).try_for_each(check)?;
    }
    Ok(())
}
