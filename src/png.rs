//! PNG copies of the SVG figures, for slides: rendered with resvg (pure Rust, no system
//! library), text in the system's sans-serif font (DejaVu Sans where installed, as the SVGs ask).

use anyhow::{Context, Result};
use std::path::Path;
use std::sync::OnceLock;

fn fonts() -> &'static std::sync::Arc<resvg::usvg::fontdb::Database> {
    static DB: OnceLock<std::sync::Arc<resvg::usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        db.load_system_fonts();
        if db.is_empty() {
            eprintln!(
                "warning: no system fonts found: the PNG figures will have no text (the SVGs are complete); \
                 install one, e.g. `apt-get install fonts-dejavu-core`"
            );
        }
        db.set_sans_serif_family("DejaVu Sans");
        std::sync::Arc::new(db)
    })
}

/// Renders `svg` to a PNG image at twice its nominal size (sharp on slides).
pub fn png_bytes(svg: &str) -> Result<Vec<u8>> {
    let opt = resvg::usvg::Options { fontdb: fonts().clone(), ..Default::default() };
    let tree = resvg::usvg::Tree::from_str(svg, &opt).context("parsing the SVG")?;
    let scale = 2.0;
    let size = tree.size().to_int_size().scale_by(scale).context("empty figure")?;
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).context("figure too large")?;
    resvg::render(&tree, resvg::tiny_skia::Transform::from_scale(scale, scale), &mut pixmap.as_mut());
    pixmap.encode_png().context("encoding the PNG")
}

/// Writes the PNG of `svg` to `path` atomically.
pub fn write_png(svg: &str, path: &Path) -> Result<()> {
    let bytes = png_bytes(svg)?;
    let tmp = path.with_extension("png.tmp");
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming {}", tmp.display()))?;
    Ok(())
}
