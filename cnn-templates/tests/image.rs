//! PNG images as lattices.

use cnn_templates::{ImageError, PixelMode, gray_level, read_png, side_by_side, write_png};
use cnn_testkit::Scratch;
use ndarray::{Array2, arr2};
use proptest::prelude::*;
use std::path::PathBuf;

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
    let dir =
        Scratch::new("templates-image-black-is-plus-one-and-white-minus-one-in-every-colour-type");
    let p = dir.join("gray.png");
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
    let p = dir.join("rgb.png");
    encode(
        &p,
        2,
        1,
        png::ColorType::Rgb,
        png::BitDepth::Eight,
        &[0, 0, 0, 255, 255, 255],
    );
    assert_eq!(read_png(&p).unwrap(), arr2(&[[1.0, -1.0]]));
    let p = dir.join("rgba.png");
    encode(
        &p,
        2,
        1,
        png::ColorType::Rgba,
        png::BitDepth::Eight,
        &[0, 0, 0, 0, 255, 255, 255, 255],
    );
    assert_eq!(read_png(&p).unwrap(), arr2(&[[1.0, -1.0]]));
    let p = dir.join("gray16.png");
    encode(
        &p,
        2,
        1,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &[0, 0, 255, 255],
    );
    assert_eq!(read_png(&p).unwrap(), arr2(&[[1.0, -1.0]]));
    let p = dir.join("gray1.png");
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
        let dir = Scratch::new("templates-image-gray-images-round-trip");
        let rows = values.len().div_ceil(cols);
        let mut v = values.clone();
        v.resize(rows * cols, 128);
        let lattice = Array2::from_shape_fn((rows, cols), |(i, j)| 1.0 - 2.0 * f64::from(v[i * cols + j]) / 255.0);
        let p = dir.join("round.png");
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
    let dir = Scratch::new("templates-image-bad-files-name-themselves-and-leave-nothing-behind");
    let missing = dir.join("missing.png");
    assert!(
        matches!(read_png(&missing), Err(ImageError::Io { ref path, .. }) if path.contains("missing.png"))
    );
    let text = dir.join("text.png");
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
    let big = dir.join("big.png");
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
    let nowhere = dir.join("no-dir").join("out.png");
    let e = write_png(&nowhere, Array2::zeros((2, 2)).view(), PixelMode::Gray).unwrap_err();
    // The path once, then the system's reason.
    let shown = nowhere.display().to_string();
    assert_eq!(e.to_string().matches(&shown).count(), 1, "{e}");
    assert!(e.to_string().starts_with(&format!("{shown}: ")), "{e}");
    assert!(!nowhere.exists());
}

/// Every format in and out: a lattice written as PNG, JPEG, TIFF, BMP and PGM reads back
/// (JPEG within its loss), and a path with no known extension is refused by name.
#[test]
fn every_common_format_goes_in_and_out() {
    let dir = Scratch::new("templates-image-every-common-format-goes-in-and-out");
    use cnn_templates::{read_image, write_image};
    let lattice =
        Array2::from_shape_fn(
            (16, 24),
            |(i, j)| {
                if (i / 4 + j / 4) % 2 == 0 { 1.0 } else { -1.0 }
            },
        );
    let ramp = Array2::from_shape_fn((9, 11), |(i, j)| (i as f64 - j as f64) / 12.0);
    for ext in ["png", "jpg", "jpeg", "tif", "tiff", "bmp", "pgm", "pnm"] {
        let p = dir.join(format!("board.{ext}"));
        write_image(&p, lattice.view(), PixelMode::Threshold).unwrap();
        let back = read_image(&p).unwrap();
        let lossy = matches!(ext, "jpg" | "jpeg");
        let worst = back
            .iter()
            .zip(&lattice)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst <= if lossy { 0.3 } else { 0.0 }, "{ext}: {worst}");
        // Grays: 16 bits where the format holds them, 8 in JPEG and BMP.
        let p = dir.join(format!("ramp.{ext}"));
        write_image(&p, ramp.view(), PixelMode::Gray).unwrap();
        let back = read_image(&p).unwrap();
        let step = match ext {
            "png" | "tif" | "tiff" | "pgm" | "pnm" => 1.0 / 65535.0,
            "bmp" => 1.0 / 255.0,
            _ => 0.05,
        };
        let worst = back
            .iter()
            .zip(&ramp)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst <= step + 1e-12, "{ext}: {worst} > {step}");
    }
    // A .pgm file is a binary graymap (P5), which every reader knows.
    let bytes = std::fs::read(dir.join("ramp.pgm")).unwrap();
    assert_eq!(&bytes[..2], b"P5");
    let p = dir.join("board.xyz");
    let e = write_image(&p, lattice.view(), PixelMode::Threshold).unwrap_err();
    assert!(matches!(e, ImageError::UnknownFormat { .. }), "{e}");
    assert!(e.to_string().starts_with(&p.display().to_string()), "{e}");
}

/// A JPEG made by another encoder goes in; a TIFF comes out; 16-bit samples keep their
/// precision (two levels one apart are two lattice values 2/65535 apart).
#[test]
fn a_jpeg_goes_in_a_tiff_comes_out_and_16_bits_are_kept() {
    let dir = Scratch::new("templates-image-a-jpeg-goes-in-a-tiff-comes-out-and-16-bits-are-kept");
    use cnn_templates::{read_image, write_image};
    let rgb = image::RgbImage::from_fn(8, 8, |x, _| {
        if x < 4 {
            image::Rgb([0, 0, 0])
        } else {
            image::Rgb([255, 255, 255])
        }
    });
    let jpeg = dir.join("halves.jpg");
    rgb.save_with_format(&jpeg, image::ImageFormat::Jpeg)
        .unwrap();
    let x = read_image(&jpeg).unwrap();
    assert_eq!(x.dim(), (8, 8));
    assert!(x.column(0).iter().all(|&v| v > 0.9) && x.column(7).iter().all(|&v| v < -0.9));
    let tiff = dir.join("halves.tif");
    write_image(&tiff, x.view(), PixelMode::Threshold).unwrap();
    let back = image::open(&tiff).unwrap().into_luma8();
    assert_eq!(back.get_pixel(0, 0).0, [0]);
    assert_eq!(back.get_pixel(7, 7).0, [255]);
    let wide = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(2, 1, vec![30000, 30001])
        .unwrap();
    let p = dir.join("levels16.png");
    wide.save(&p).unwrap();
    let x = read_image(&p).unwrap();
    assert!((x[(0, 0)] - (1.0 - 2.0 * 30000.0 / 65535.0)).abs() < 1e-12);
    assert!(((x[(0, 0)] - x[(0, 1)]) - 2.0 / 65535.0).abs() < 1e-12);
}
