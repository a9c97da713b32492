//! The article's Figure 3 as a PNG: the page view of `surfcache-debugger`
//! (pages in columns labelled with their heights, surfaces outlined in
//! green, waste red, free gaps purple, use per height class on the right).

use std::hash::Hash;

use anyhow::{Context, Result};
use surfcache::{ClassStats, PageView};

use crate::output::Pending;

/// Draws the pages and the per-class graph as a PNG into `out` (opened
/// before the work) and gives it its name.
/// Returns how many pages were drawn (the rest did not fit).
pub fn write_debugger<'a, K: Hash + Eq + Clone + 'a>(
    mut out: Pending,
    pages: impl Iterator<Item = PageView<'a, K>>,
    classes: impl Iterator<Item = ClassStats>,
) -> Result<usize> {
    let pages: Vec<PageView<'a, K>> = pages.collect();
    let classes: Vec<ClassStats> = classes.collect();
    let fig = surfcache_debugger::figure(&pages, &classes);
    image::RgbImage::from_raw(fig.width, fig.height, fig.to_rgb8())
        .context("debugger picture size")?
        .write_to(&mut out, image::ImageFormat::Png)
        .with_context(|| format!("writing {}", out.path().display()))?;
    out.commit()?;
    Ok(fig.drawn)
}
