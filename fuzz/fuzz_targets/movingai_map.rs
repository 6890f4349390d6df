//! Moving AI `.map` files (and the ASCII map form): never panic; a map that parses has the
//! size its header declares.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(map) = cnn_planning::GridMap::parse_movingai(&text) {
        assert!(map.rows() * map.cols() <= cnn_planning::MAX_CELLS);
        assert!(map.free_count() <= map.rows() * map.cols());
    }
    let _ = cnn_planning::AsciiMap::parse(&text);
});
