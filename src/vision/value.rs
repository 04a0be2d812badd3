//! The value plane (Eq. 24): V = max(R, G, B) / 255, the one channel the matcher uses;
//! hue and saturation are left out because the parts are told apart by shape.

use image::{DynamicImage, GenericImageView};

/// A single-channel float image, row-major, pixel (i, j) centred at x = i, y = j.
#[derive(Debug, Clone, PartialEq)]
pub struct Plane {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl Plane {
    pub fn new(width: usize, height: usize) -> Plane {
        Plane {
            width,
            height,
            data: vec![0.0; width * height],
        }
    }

    #[inline(always)]
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    pub fn row(&self, y: usize) -> &[f32] {
        &self.data[y * self.width..(y + 1) * self.width]
    }
}

/// The value plane of an image, and its alpha as a mask (1 where alpha ≥ 128, else 0),
/// or None when the image has no alpha channel or is fully opaque.
pub fn value_plane(img: &DynamicImage) -> (Plane, Option<Plane>) {
    let (w, h) = img.dimensions();
    let (w, h) = (w as usize, h as usize);
    let value = |r: u8, g: u8, b: u8| f32::from(r.max(g).max(b)) / 255.0;
    // 8-bit RGB and RGBA are read in place (a scene is 1.3 Mpx: converting it to
    // RGBA first and filling a mask it does not need took longer than reading it).
    let rgba = match img {
        DynamicImage::ImageRgb8(rgb) => {
            let data = rgb
                .as_raw()
                .chunks_exact(3)
                .map(|p| value(p[0], p[1], p[2]));
            return (plane(w, h, data.collect()), None);
        }
        DynamicImage::ImageRgba8(rgba) => std::borrow::Cow::Borrowed(rgba),
        other => std::borrow::Cow::Owned(other.to_rgba8()),
    };
    let raw = rgba.as_raw();
    let v = raw
        .chunks_exact(4)
        .map(|p| value(p[0], p[1], p[2]))
        .collect();
    let opaque = raw.chunks_exact(4).all(|p| p[3] >= 128);
    let mask = (img.color().has_alpha() && !opaque).then(|| {
        let on = raw
            .chunks_exact(4)
            .map(|p| if p[3] >= 128 { 1.0 } else { 0.0 });
        plane(w, h, on.collect())
    });
    (plane(w, h, v), mask)
}

fn plane(width: usize, height: usize, data: Vec<f32>) -> Plane {
    debug_assert_eq!(data.len(), width * height);
    Plane {
        width,
        height,
        data,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{Rgb, RgbImage, Rgba, RgbaImage};

    #[test]
    fn value_is_the_largest_channel() {
        let mut img = RgbImage::new(2, 1);
        img.put_pixel(0, 0, Rgb([10, 200, 30]));
        img.put_pixel(1, 0, Rgb([255, 0, 0]));
        let (v, mask) = value_plane(&DynamicImage::ImageRgb8(img));
        assert_eq!(v.data, [200.0 / 255.0, 1.0]);
        assert!(mask.is_none());
    }

    #[test]
    fn grey_and_opaque_images_read_as_rgba_do() {
        let grey = DynamicImage::ImageLuma8(image::GrayImage::from_raw(2, 1, vec![0, 51]).unwrap());
        let (v, mask) = value_plane(&grey);
        assert_eq!(v.data, [0.0, 0.2]);
        assert!(mask.is_none());
        let opaque = RgbaImage::from_raw(1, 1, vec![9, 8, 7, 200]).unwrap();
        let (v, mask) = value_plane(&DynamicImage::ImageRgba8(opaque));
        assert_eq!(v.data, [9.0 / 255.0]);
        assert!(mask.is_none(), "alpha 200 everywhere is no mask");
    }

    #[test]
    fn alpha_becomes_a_mask() {
        let mut img = RgbaImage::new(2, 1);
        img.put_pixel(0, 0, Rgba([1, 2, 3, 255]));
        img.put_pixel(1, 0, Rgba([1, 2, 3, 0]));
        let (_, mask) = value_plane(&DynamicImage::ImageRgba8(img));
        assert_eq!(mask.unwrap().data, [1.0, 0.0]);
    }
}
