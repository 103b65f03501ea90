//! PNG images a task names: the RGB view (dimensions only), the 16-bit depth map, the object mask.

use std::io::Cursor;
use std::path::Path;

use ::image::codecs::png::PngDecoder;
use ::image::{DynamicImage, ImageDecoder, Limits};

use super::read::{ReadFailure, guard_panics, read_bounded};

/// Images wider or taller than this are refused.
pub const MAX_IMAGE_SIDE: u32 = 16_384;
/// Most memory the decoder may allocate (1 GiB).
pub const MAX_IMAGE_ALLOC_BYTES: u64 = 1024 * 1024 * 1024;

const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";

/// Size and pixel layout of a decoded colour image.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ImageInfo {
    pub width: u32,
    pub height: u32,
    /// The `image` crate's colour type name, e.g. "Rgb8", "Rgba8", "L16".
    pub color: String,
}

/// A depth map in the file's raw 16-bit units (metres = value × depth_scale), row-major.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DepthImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<u16>,
}

/// An object mask, row-major; `true` where the pixel is selected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mask {
    pub width: u32,
    pub height: u32,
    pub data: Vec<bool>,
}

impl Mask {
    /// Number of selected pixels.
    pub fn selected_count(&self) -> usize {
        self.data.iter().filter(|&&selected| selected).count()
    }
}

/// Why an image file could not be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ImageError {
    #[error("cannot read the image file: {reason}")]
    Io { reason: String },
    #[error("image file is {bytes} bytes, larger than the limit of {limit} bytes")]
    TooLarge { bytes: u64, limit: u64 },
    #[error("image is {width}×{height} pixels; each side may be at most {limit} pixels")]
    DimensionsTooLarge { width: u32, height: u32, limit: u32 },
    #[error("cannot decode the PNG image: {reason}")]
    Decode { reason: String },
    #[error(
        "depth image is {found}, but depth must be a single-channel 16-bit PNG (L16) in millimetres; set depth_scale if the units differ"
    )]
    DepthNot16Bit { found: String },
}

/// Decodes any PNG (grey, RGB, with or without alpha, 8 or 16 bits) and reports its size.
pub fn load_rgb(path: &Path) -> Result<ImageInfo, ImageError> {
    let image = decode_png(path)?;
    Ok(ImageInfo {
        width: image.width(),
        height: image.height(),
        color: color_name(&image),
    })
}

/// Decodes a single-channel 16-bit PNG depth map; anything else is [`ImageError::DepthNot16Bit`].
pub fn load_depth(path: &Path) -> Result<DepthImage, ImageError> {
    match decode_png(path)? {
        DynamicImage::ImageLuma16(depth) => Ok(DepthImage {
            width: depth.width(),
            height: depth.height(),
            data: depth.into_raw(),
        }),
        other => Err(ImageError::DepthNot16Bit {
            found: color_name(&other),
        }),
    }
}

/// Decodes a grey or colour PNG mask: a pixel is selected where any colour channel is nonzero
/// (alpha is ignored).
pub fn load_mask(path: &Path) -> Result<Mask, ImageError> {
    let image = decode_png(path)?;
    let (width, height) = (image.width(), image.height());
    let data = match &image {
        DynamicImage::ImageLuma8(pixels) => selected(pixels.as_raw(), 1, 1),
        DynamicImage::ImageLumaA8(pixels) => selected(pixels.as_raw(), 2, 1),
        DynamicImage::ImageRgb8(pixels) => selected(pixels.as_raw(), 3, 3),
        DynamicImage::ImageRgba8(pixels) => selected(pixels.as_raw(), 4, 3),
        DynamicImage::ImageLuma16(pixels) => selected(pixels.as_raw(), 1, 1),
        DynamicImage::ImageLumaA16(pixels) => selected(pixels.as_raw(), 2, 1),
        DynamicImage::ImageRgb16(pixels) => selected(pixels.as_raw(), 3, 3),
        DynamicImage::ImageRgba16(pixels) => selected(pixels.as_raw(), 4, 3),
        // PNG decodes to the integer layouts above; convert anything else once.
        other => selected(other.to_rgb16().as_raw(), 3, 3),
    };
    Ok(Mask {
        width,
        height,
        data,
    })
}

/// For interleaved samples with `channels` per pixel, selects pixels whose first
/// `color_channels` samples are not all zero.
fn selected<T: Copy + Default + PartialEq>(
    samples: &[T],
    channels: usize,
    color_channels: usize,
) -> Vec<bool> {
    let zero = T::default();
    samples
        .chunks_exact(channels)
        .map(|pixel| pixel[..color_channels].iter().any(|&sample| sample != zero))
        .collect()
}

fn color_name(image: &DynamicImage) -> String {
    format!("{:?}", image.color())
}

fn decode_png(path: &Path) -> Result<DynamicImage, ImageError> {
    let bytes = read_bounded(path).map_err(|failure| match failure {
        ReadFailure::Io { reason } => ImageError::Io { reason },
        ReadFailure::TooLarge { bytes, limit } => ImageError::TooLarge { bytes, limit },
    })?;
    if !bytes.starts_with(PNG_SIGNATURE) {
        return Err(ImageError::Decode {
            reason: "not a PNG file (it does not start with the PNG signature)".to_string(),
        });
    }
    guard_panics(|| decode_png_bytes(&bytes)).map_err(|reason| ImageError::Decode { reason })?
}

fn decode_png_bytes(bytes: &[u8]) -> Result<DynamicImage, ImageError> {
    let decode_error = |error: ::image::ImageError| ImageError::Decode {
        reason: error.to_string(),
    };
    let mut alloc_only = Limits::default();
    alloc_only.max_alloc = Some(MAX_IMAGE_ALLOC_BYTES);
    let mut decoder =
        PngDecoder::with_limits(Cursor::new(bytes), alloc_only).map_err(decode_error)?;
    let (width, height) = decoder.dimensions();
    if width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
        return Err(ImageError::DimensionsTooLarge {
            width,
            height,
            limit: MAX_IMAGE_SIDE,
        });
    }
    let mut limits = Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    limits.max_alloc = Some(MAX_IMAGE_ALLOC_BYTES);
    decoder.set_limits(limits).map_err(decode_error)?;
    DynamicImage::from_decoder(decoder).map_err(decode_error)
}
