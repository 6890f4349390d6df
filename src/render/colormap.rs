//! Colour maps.

/// The viridis colour map at `t` in [0, 1] (clamped), by linear interpolation between nine
/// of its stops. The stops are matplotlib's viridis values (S. van der Walt and N. Smith,
/// 2015), rounded to 8 bits.
pub fn viridis(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 9] = [
        [68.0, 1.0, 84.0],
        [71.0, 45.0, 123.0],
        [59.0, 82.0, 139.0],
        [44.0, 114.0, 142.0],
        [33.0, 145.0, 140.0],
        [39.0, 173.0, 129.0],
        [92.0, 200.0, 99.0],
        [170.0, 220.0, 50.0],
        [253.0, 231.0, 37.0],
    ];
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f64;
    let mut out = [0u8; 3];
    for (o, (a, b)) in out.iter_mut().zip(STOPS[k].iter().zip(&STOPS[k + 1])) {
        *o = (a + (b - a) * f).round() as u8;
    }
    out
}

/// A colour for robot `i`: a fixed, well-separated palette that repeats.
pub fn robot_colour(i: usize) -> [u8; 3] {
    const PALETTE: [[u8; 3]; 10] = [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [127, 127, 127],
        [188, 189, 34],
        [23, 190, 207],
    ];
    PALETTE[i % PALETTE.len()]
}
