//! What a program's run holds, counted by an allocator that sees every byte the test thread
//! holds: the bytes a pixel the docs state, for every file of the CANDY library.
//!
//! A workspace test: it reads the library from `../shared/data/candy` beside the checkout.

use cnn_core::Execution;
use cnn_templates::{RunOptions, TemFile, run_file};
use cnn_testkit::counting::measured;
use ndarray::Array2;

#[global_allocator]
static COUNTING: cnn_testkit::counting::Counting = cnn_testkit::counting::Counting;

/// The bytes a pixel a run of `file` holds: the growth of its peak from a 32² image to a
/// 64² one, a few steps each, serial (so that every byte is this thread's).
fn bytes_a_pixel(file: &TemFile) -> f64 {
    let mut peaks = [0; 2];
    for (peak, n) in peaks.iter_mut().zip([32usize, 64]) {
        let image = Array2::from_shape_fn(
            (n, n),
            |(i, j)| {
                if (i * 7 + j * 3) % 5 < 2 { 1.0 } else { -1.0 }
            },
        );
        let options = RunOptions::default()
            .with_max_steps(3)
            .with_execution(Execution::Serial);
        let (_, held) = measured(|| run_file(file, image.view(), Some(image.view()), &options));
        *peak = held;
    }
    (peaks[1] as f64 - peaks[0] as f64) / (64.0 * 64.0 - 32.0 * 32.0)
}

/// A one-layer program with a 3 × 3 control template and a centre-only feedback holds 32
/// bytes a pixel (the figure `Program`'s docs give); no file of the library holds more than
/// 900.
#[test]
fn every_file_holds_the_bytes_a_pixel_the_docs_state() {
    let dir = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/candy"
    ));
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("tem")))
        .collect();
    paths.sort();
    assert_eq!(paths.len(), 165);
    let mut most = (0.0, String::new());
    for path in &paths {
        let Ok((file, _)) = TemFile::parse_lenient(&TemFile::text(&std::fs::read(path).unwrap()))
        else {
            continue;
        };
        let b = bytes_a_pixel(&file);
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if ["EDGE.tem", "LOGAND.tem", "SHIFTE.tem"].contains(&name.as_str()) {
            eprintln!("{name}: {b:.1}");
            assert!((31.0..=34.0).contains(&b), "{name}: {b:.1} bytes a pixel");
        }
        if b > most.0 {
            most = (b, name);
        }
    }
    assert!(most.0 <= 900.0, "{}: {:.1} bytes a pixel", most.1, most.0);
}
