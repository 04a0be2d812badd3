//! SVG to PNG, for `--plot FILE.png`: resvg renders the same SVG the .svg output holds,
//! with the system's fonts (labels need a sans-serif font such as DejaVu Sans, Debian's
//! `fonts-dejavu-core`; without any font the lines still render).

use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use resvg::{tiny_skia, usvg};

/// The bytes of a picture file for `flag` (`--plot`, `--poses`, …): the SVG itself for
/// a .svg path, rendered for a .png path.
///
/// # Errors
/// Any other extension, or the rendering fails.
pub fn picture(flag: &str, path: &Path, svg: &str) -> Result<Vec<u8>> {
    match extension(path).as_str() {
        "svg" => Ok(svg.as_bytes().to_vec()),
        "png" => svg_to_png(svg)
            .with_context(|| format!("{flag} {}: rendering the picture", path.display())),
        _ => bail!(
            "{flag} {}: the file must end in .svg or .png",
            path.display()
        ),
    }
}

/// A path's extension in lower case ("" for none): what kind of picture to write.
pub fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Renders SVG text to PNG bytes at its own size.
///
/// # Errors
/// The SVG does not parse, or the picture is empty.
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>> {
    svg_to_pixmap(svg)?
        .encode_png()
        .map_err(|e| anyhow!("encoding PNG: {e}"))
}

/// Renders SVG text at its own size: premultiplied RGBA, transparent where nothing is drawn.
///
/// # Errors
/// The SVG does not parse, or the picture is empty.
pub fn svg_to_pixmap(svg: &str) -> Result<tiny_skia::Pixmap> {
    let mut opt = usvg::Options::default();
    opt.fontdb_mut().load_system_fonts();
    let tree = usvg::Tree::from_str(svg, &opt).map_err(|e| anyhow!("invalid SVG: {e}"))?;
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| anyhow!("the chart has no area ({}×{})", size.width(), size.height()))?;
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
    Ok(pixmap)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_a_square() {
        let png = svg_to_png(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="8" height="6"><rect width="8" height="6" fill="red"/></svg>"#,
        )
        .unwrap();
        assert_eq!(&png[1..4], b"PNG");
        // Width and height sit big-endian in the IHDR chunk.
        assert_eq!(u32::from_be_bytes([png[16], png[17], png[18], png[19]]), 8);
        assert_eq!(u32::from_be_bytes([png[20], png[21], png[22], png[23]]), 6);
    }

    #[test]
    fn rejects_garbage() {
        assert!(svg_to_png("<not svg").is_err());
    }
}
