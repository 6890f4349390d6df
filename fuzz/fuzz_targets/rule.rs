//! B/S, S/B and B/S/C rule strings: never panic; a rule that parses reads back from its own
//! notation.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(rule) = cnn_templates::Rule::parse(&text) {
        assert_eq!(cnn_templates::Rule::parse(&rule.notation()).expect("notation reads back"), rule);
    }
});
