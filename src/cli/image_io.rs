//! Reading images safely: the header is read first and an image larger than
//! [`MAX_PIXELS`] is refused before any pixel is decoded, so a forged header cannot make
//! asmplan allocate gigabytes; a file that is not an image or is cut short is a clear error.

use std::io::Cursor;
use std::path::Path;

use anyhow::{anyhow, bail, Result};
use image::{DynamicImage, ImageReader, Limits};

use super::io::{display_name, read_bytes, MAX_IMAGE_BYTES};

/// 64 megapixels: 50 times the paper's 1296 × 966 camera.
pub const MAX_PIXELS: u64 = 64_000_000;

/// Decodes an image file (PNG, or any format `image` knows by its content); `-` reads
/// standard input.
///
/// # Errors
/// Unreadable, not an image, too large, or truncated/corrupt.
pub fn load(path: &Path) -> Result<DynamicImage> {
    decode(&display_name(path), &read_bytes(path, MAX_IMAGE_BYTES)?)
}

/// Decodes an image file's bytes; `name` is the file's name in messages.
///
/// # Errors
/// Not an image, too large, or truncated/corrupt.
pub fn decode(name: &str, bytes: &[u8]) -> Result<DynamicImage> {
    let open = |max_alloc: u64| {
        let mut reader = ImageReader::new(Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| anyhow!("{name}: cannot read the file: {e}"))?;
        let mut limits = Limits::default();
        limits.max_alloc = Some(max_alloc);
        reader.limits(limits);
        Ok::<_, anyhow::Error>(reader)
    };
    // The header is read with a small allocation cap: it holds the ancillary chunks,
    // and a compressed colour profile (iCCP) could otherwise inflate to gigabytes.
    let reader = open(MAX_HEADER_ALLOC)?;
    if reader.format().is_none() {
        bail!("{name}: not an image (PNG expected)");
    }
    let (w, h) = reader.into_dimensions().map_err(|e| {
        anyhow!("{name}: not an image (PNG expected), or its header is too large: {e}")
    })?;
    let pixels = u64::from(w) * u64::from(h);
    if pixels > MAX_PIXELS {
        bail!("{name}: {w}×{h} is larger than asmplan reads ({MAX_PIXELS} pixels); scale the image down first");
    }
    if pixels == 0 {
        bail!("{name}: the image has no pixels ({w}×{h})");
    }
    // Eight bytes a pixel (16-bit RGBA) and the header's allowance.
    let mut reader = open(pixels * 8 + MAX_HEADER_ALLOC)?;
    let mut limits = Limits::default();
    limits.max_image_width = Some(w);
    limits.max_image_height = Some(h);
    limits.max_alloc = Some(pixels * 8 + MAX_HEADER_ALLOC);
    reader.limits(limits);
    reader
        .decode()
        .map_err(|e| anyhow!("{name}: the image is truncated or corrupt: {e}"))
}

/// The most memory the header of an image may take (its ancillary chunks: colour
/// profile, text).
const MAX_HEADER_ALLOC: u64 = 16 << 20;

/// Encodes an image as PNG bytes.
///
/// # Errors
/// Encoding fails (it does not for an in-memory RGBA image; passed on all the same).
pub fn encode_png(img: &image::RgbaImage) -> Result<Vec<u8>> {
    let mut png = Vec::new();
    DynamicImage::ImageRgba8(img.clone())
        .write_to(&mut Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| anyhow!("encoding a PNG: {e}"))?;
    Ok(png)
}
