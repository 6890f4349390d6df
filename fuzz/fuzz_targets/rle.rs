//! Golly RLE patterns: never panic; what parses writes back and parses to the same thing.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(p) = cnn_templates::Pattern::parse(&text) {
        let again = cnn_templates::Pattern::parse(&p.write()).expect("written patterns read back");
        assert_eq!(again, p);
    }
});
