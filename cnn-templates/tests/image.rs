//! PNG images as lattices.

use cnn_templates::{ImageError, PixelMode, gray_level, read_png, side_by_side, write_png};
use ndarray::{Array2, arr2};
use proptest::prelude::*;
use std::path::PathBuf;

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cnn-templates-image-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Encodes raw samples with the `png` crate, independently of the code under test.
fn encode(
    path: &PathBuf,
    w: u32,
    h: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) {
    let file = std::fs::File::create(path).unwrap();
    let mut e = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    e.set_color(color);
    e.set_depth(depth);
    let mut writer = e.write_header().unwrap();
    writer.write_image_data(data).unwrap();
}

#[test]
fn black_is_plus_one_and_white_minus_one_in_every_colour_type() {
    let p = temp("gray.png");
    encode(
        &p,
        3,
        1,
        png::ColorType::Grayscale,
        png::BitDepth::Eight,
        &[0, 255, 51],
    );
    let x = read_png(&p).unwrap();
    assert_eq!(x[(0, 0)], 1.0);
    assert_eq!(x[(0, 1)], -1.0);
    assert!((x[(0, 2)] - 0.6).abs() < 1e-12);
    let p = temp("rgb.png");
    encode(
        &p,
        2,
        1,
        png::ColorType::Rgb,
        png::BitDepth::Eight,
        &[0, 0, 0, 255, 255, 255],
    );
    assert_eq!(read_png(&p).unwrap(), arr2(&[[1.0, -1.0]]));
    let p = temp("rgba.png");
    encode(
        &p,
        2,
        1,
        png::ColorType::Rgba,
        png::BitDepth::Eight,
        &[0, 0, 0, 0, 255, 255, 255, 255],
    );
    assert_eq!(read_png(&p).unwrap(), arr2(&[[1.0, -1.0]]));
    let p = temp("gray16.png");
    encode(
        &p,
        2,
        1,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &[0, 0, 255, 255],
    );
    assert_eq!(read_png(&p).unwrap(), arr2(&[[1.0, -1.0]]));
    let p = temp("gray1.png");
    encode(
        &p,
        8,
        1,
        png::ColorType::Grayscale,
        png::BitDepth::One,
        &[0b1010_0000],
    );
    assert_eq!(
        read_png(&p).unwrap().row(0).to_vec(),
        vec![-1.0, 1.0, -1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    );
}

proptest! {
    #[test]
    fn gray_images_round_trip(values in prop::collection::vec(0u8..=255, 1..60), cols in 1usize..8) {
        let rows = values.len().div_ceil(cols);
        let mut v = values.clone();
        v.resize(rows * cols, 128);
        let lattice = Array2::from_shape_fn((rows, cols), |(i, j)| 1.0 - 2.0 * f64::from(v[i * cols + j]) / 255.0);
        let p = temp("round.png");
        write_png(&p, lattice.view(), PixelMode::Gray).unwrap();
        let back = read_png(&p).unwrap();
        for (a, b) in back.iter().zip(lattice.iter()) {
            prop_assert!((a - b).abs() < 1e-9, "{} vs {}", a, b);
        }
        write_png(&p, lattice.view(), PixelMode::Threshold).unwrap();
        let thresholded = read_png(&p).unwrap();
        for (a, b) in thresholded.iter().zip(lattice.iter()) {
            prop_assert_eq!(*a, if *b > 0.0 { 1.0 } else { -1.0 });
        }
    }
}

#[test]
fn levels_and_side_by_side() {
    assert_eq!(gray_level(1.0, PixelMode::Gray), 0);
    assert_eq!(gray_level(-3.0, PixelMode::Gray), 255);
    assert_eq!(gray_level(0.0, PixelMode::Threshold), 255);
    let both = side_by_side(arr2(&[[1.0], [1.0]]).view(), arr2(&[[-0.5]]).view(), 2);
    assert_eq!(both, arr2(&[[1.0, 0.0, 0.0, -0.5], [1.0, 0.0, 0.0, -1.0]]));
}

#[test]
fn bad_files_name_themselves_and_leave_nothing_behind() {
    let missing = temp("missing.png");
    assert!(
        matches!(read_png(&missing), Err(ImageError::Io { ref path, .. }) if path.contains("missing.png"))
    );
    let text = temp("text.png");
    std::fs::write(&text, "not a png").unwrap();
    assert!(matches!(read_png(&text), Err(ImageError::Decode { .. })));
    // The system's and the decoder's errors are kept as the source.
    let e = read_png(&missing).unwrap_err();
    let source = std::error::Error::source(&e).expect("an I/O source");
    assert_eq!(
        source
            .downcast_ref::<std::io::Error>()
            .map(std::io::Error::kind),
        Some(std::io::ErrorKind::NotFound)
    );
    let e = read_png(&text).unwrap_err();
    assert!(std::error::Error::source(&e).is_some(), "{e}");
    let big = temp("big.png");
    encode(
        &big,
        4,
        4,
        png::ColorType::Grayscale,
        png::BitDepth::Eight,
        &[0; 16],
    );
    assert!(matches!(
        cnn_templates::read_png_limited(&big, 15),
        Err(ImageError::TooLarge {
            width: 4,
            height: 4,
            limit: 15,
            ..
        })
    ));
    assert!(cnn_templates::read_png_limited(&big, 16).is_ok());
    let nowhere = temp("no-dir").join("out.png");
    let e = write_png(&nowhere, Array2::zeros((2, 2)).view(), PixelMode::Gray).unwrap_err();
    // The path once, then the system's reason.
    let shown = nowhere.display().to_string();
    assert_eq!(e.to_string().matches(&shown).count(), 1, "{e}");
    assert!(e.to_string().starts_with(&format!("{shown}: ")), "{e}");
    assert!(!nowhere.exists());
}
