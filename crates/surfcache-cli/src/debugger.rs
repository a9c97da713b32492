//! The article's Figure 3 as a PNG: the page view of `surfcache-debugger`
//! (pages in columns labelled with their heights, surfaces outlined in
//! green, waste red, free gaps purple, use per height class on the right).

use std::hash::Hash;
use std::path::Path;

use anyhow::{Context, Result};
use surfcache::{ClassStats, PageView};

/// Draws the pages and the per-class graph into a PNG at `path`.
/// Returns how many pages were drawn (the rest did not fit).
pub fn write_debugger<'a, K: Hash + Eq + Clone + 'a>(
    path: &Path,
    pages: impl Iterator<Item = PageView<'a, K>>,
    classes: impl Iterator<Item = ClassStats>,
) -> Result<usize> {
    let pages: Vec<PageView<'a, K>> = pages.collect();
    let classes: Vec<ClassStats> = classes.collect();
    let fig = surfcache_debugger::figure(&pages, &classes);
    image::RgbImage::from_raw(fig.width, fig.height, fig.to_rgb8())
        .context("debugger picture size")?
        .save(path)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(fig.drawn)
}
