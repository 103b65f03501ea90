//! PNG loading: RGB dimensions, exact 16-bit depth round trip, mask selection, refusals.

use std::path::PathBuf;

use image::{GrayImage, ImageBuffer, Luma, Rgb, RgbImage, Rgba, RgbaImage};
use tempfile::TempDir;
use zerobot_compiler::inputs::image::{
    DepthImage, ImageError, ImageInfo, load_depth, load_mask, load_rgb,
};

fn path(dir: &TempDir, name: &str) -> PathBuf {
    dir.path().join(name)
}

#[test]
fn rgb_png_reports_dimensions_and_colour() {
    let dir = TempDir::new().unwrap();
    let file = path(&dir, "rgb.png");
    RgbImage::from_pixel(5, 3, Rgb([10, 20, 30]))
        .save(&file)
        .unwrap();
    assert_eq!(
        load_rgb(&file),
        Ok(ImageInfo {
            width: 5,
            height: 3,
            color: "Rgb8".to_string()
        })
    );
}

#[test]
fn depth_16_bit_round_trips_exact_values() {
    let dir = TempDir::new().unwrap();
    let file = path(&dir, "depth.png");
    let values: Vec<u16> = vec![0, 1, 255, 256, 1234, 65535];
    ImageBuffer::<Luma<u16>, _>::from_raw(3, 2, values.clone())
        .unwrap()
        .save(&file)
        .unwrap();
    assert_eq!(
        load_depth(&file),
        Ok(DepthImage {
            width: 3,
            height: 2,
            data: values
        })
    );
}

#[test]
fn depth_8_bit_is_refused() {
    let dir = TempDir::new().unwrap();
    let file = path(&dir, "depth8.png");
    GrayImage::from_pixel(4, 4, Luma([7])).save(&file).unwrap();
    let error = load_depth(&file).unwrap_err();
    assert_eq!(
        error,
        ImageError::DepthNot16Bit {
            found: "L8".to_string()
        }
    );
    assert_eq!(
        error.to_string(),
        "depth image is L8, but depth must be a single-channel 16-bit PNG (L16) in millimetres; set depth_scale if the units differ"
    );
}

#[test]
fn colour_depth_is_refused() {
    let dir = TempDir::new().unwrap();
    let file = path(&dir, "depth_rgb.png");
    ImageBuffer::<Rgb<u16>, _>::from_pixel(2, 2, Rgb([1, 2, 3]))
        .save(&file)
        .unwrap();
    assert_eq!(
        load_depth(&file),
        Err(ImageError::DepthNot16Bit {
            found: "Rgb16".to_string()
        })
    );
}

#[test]
fn mask_selects_nonzero_colour_and_ignores_alpha() {
    let dir = TempDir::new().unwrap();
    let file = path(&dir, "mask.png");
    let mut mask = RgbaImage::from_pixel(4, 3, Rgba([0, 0, 0, 255]));
    mask.put_pixel(0, 0, Rgba([255, 255, 255, 255]));
    mask.put_pixel(1, 0, Rgba([0, 0, 1, 0]));
    mask.put_pixel(3, 2, Rgba([0, 9, 0, 255]));
    mask.put_pixel(2, 1, Rgba([0, 0, 0, 0]));
    mask.save(&file).unwrap();
    let loaded = load_mask(&file).unwrap();
    assert_eq!((loaded.width, loaded.height), (4, 3));
    assert_eq!(loaded.selected_count(), 3);
    assert!(loaded.data[0] && loaded.data[1] && loaded.data[11]);
}

#[test]
fn gray_16_bit_mask_counts_exactly() {
    let dir = TempDir::new().unwrap();
    let file = path(&dir, "mask16.png");
    ImageBuffer::<Luma<u16>, _>::from_raw(3, 1, vec![0u16, 256, 0])
        .unwrap()
        .save(&file)
        .unwrap();
    assert_eq!(load_mask(&file).unwrap().data, vec![false, true, false]);
}

#[test]
fn not_a_png_and_truncated_png_are_decode_errors() {
    let dir = TempDir::new().unwrap();
    let jpeg_like = path(&dir, "photo.png");
    std::fs::write(&jpeg_like, b"\xff\xd8\xff\xe0 not a png").unwrap();
    assert_eq!(
        load_rgb(&jpeg_like),
        Err(ImageError::Decode {
            reason: "not a PNG file (it does not start with the PNG signature)".to_string()
        })
    );
    let full = path(&dir, "full.png");
    RgbImage::from_fn(64, 64, |x, y| Rgb([x as u8, y as u8, 7]))
        .save(&full)
        .unwrap();
    let bytes = std::fs::read(&full).unwrap();
    let truncated = path(&dir, "truncated.png");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let result = load_mask(&truncated);
    assert!(
        matches!(result, Err(ImageError::Decode { .. })),
        "{result:?}"
    );
}

#[test]
fn oversized_dimensions_are_refused() {
    let dir = TempDir::new().unwrap();
    let file = path(&dir, "wide.png");
    GrayImage::new(16_385, 1).save(&file).unwrap();
    assert_eq!(
        load_rgb(&file),
        Err(ImageError::DimensionsTooLarge {
            width: 16_385,
            height: 1,
            limit: 16_384
        })
    );
}

#[test]
fn missing_image_is_an_io_error() {
    let dir = TempDir::new().unwrap();
    let error = load_depth(&path(&dir, "missing.png")).unwrap_err();
    assert_eq!(
        error.to_string(),
        "cannot read the image file: file not found"
    );
}
