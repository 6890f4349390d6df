//! CANDY `.tem` files: never panic; what parses writes back and parses to the same thing.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = cnn_templates::TemFile::parse(&text);
    if let Ok((file, _)) = cnn_templates::TemFile::parse_lenient(&text) {
        let again = cnn_templates::TemFile::parse_lenient(&file.write()).expect("written files read back");
        assert_eq!(again.0, file);
        let _ = file.linear_layers();
        let _ = file.setting();
    }
});
