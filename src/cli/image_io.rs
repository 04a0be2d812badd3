//! Reading images safely: the header is read first and an image larger than
//! [`MAX_PIXELS`] is refused before any pixel is decoded, so a forged header cannot make
//! asmplan allocate gigabytes; a file that is not an image or is cut short is a clear error.

use std::io::{Cursor, Read};
use std::path::Path;

use anyhow::{anyhow, bail, Result};
use image::{DynamicImage, ImageReader, Limits};

/// 64 megapixels: 50 times the paper's 1296 × 966 camera.
pub const MAX_PIXELS: u64 = 64_000_000;

/// Decodes an image file (PNG, or any format `image` knows by its content); `-` reads
/// standard input.
///
/// # Errors
/// Unreadable, not an image, too large, or truncated/corrupt.
pub fn load(path: &Path) -> Result<DynamicImage> {
    let stdin = path.as_os_str() == "-";
    let name = if stdin {
        "<stdin>".to_string()
    } else {
        path.display().to_string()
    };
    let bytes = if stdin {
        let mut b = Vec::new();
        std::io::stdin()
            .read_to_end(&mut b)
            .map_err(|e| anyhow!("{name}: cannot read standard input: {e}"))?;
        b
    } else {
        std::fs::read(path).map_err(|e| anyhow!("{name}: cannot read the file: {e}"))?
    };
    let open = || {
        ImageReader::new(Cursor::new(&bytes[..]))
            .with_guessed_format()
            .map_err(|e| anyhow!("{name}: cannot read the file: {e}"))
    };
    let reader = open()?;
    if reader.format().is_none() {
        bail!("{name}: not an image (PNG expected)");
    }
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| anyhow!("{name}: not an image (PNG expected): {e}"))?;
    if u64::from(w) * u64::from(h) > MAX_PIXELS {
        bail!("{name}: {w}×{h} is larger than asmplan reads ({MAX_PIXELS} pixels); scale the image down first");
    }
    let mut reader = open()?;
    let mut limits = Limits::default();
    limits.max_image_width = Some(w);
    limits.max_image_height = Some(h);
    limits.max_alloc = Some(MAX_PIXELS * 8);
    reader.limits(limits);
    reader
        .decode()
        .map_err(|e| anyhow!("{name}: the image is truncated or corrupt: {e}"))
}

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
