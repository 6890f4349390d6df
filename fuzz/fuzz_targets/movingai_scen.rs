//! Moving AI `.scen` files: never panic; rows that parse lie inside their declared map.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(rows) = cnn_planning::parse_scenarios(&text) {
        for r in rows {
            assert!(r.start.0 < r.height && r.start.1 < r.width && r.goal.0 < r.height && r.goal.1 < r.width);
            assert!(r.optimal.is_finite() && r.optimal >= 0.0);
        }
    }
});
