//! The article's Figure 3 as a PNG: the page view of `surfcache-debugger`
//! (pages in columns labelled with their heights, surfaces outlined in
//! green, waste red, free gaps purple, use per height class on the right).

use std::fs::File;
use std::hash::Hash;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{Context, Result};
use surfcache::{ClassStats, PageView};

/// Draws the pages and the per-class graph as a PNG into `out` (the file at
/// `path`, opened before the work by [`crate::output::create`]).
/// Returns how many pages were drawn (the rest did not fit).
pub fn write_debugger<'a, K: Hash + Eq + Clone + 'a>(
    path: &Path,
    mut out: BufWriter<File>,
    pages: impl Iterator<Item = PageView<'a, K>>,
    classes: impl Iterator<Item = ClassStats>,
) -> Result<usize> {
    let pages: Vec<PageView<'a, K>> = pages.collect();
    let classes: Vec<ClassStats> = classes.collect();
    let fig = surfcache_debugger::figure(&pages, &classes);
    image::RgbImage::from_raw(fig.width, fig.height, fig.to_rgb8())
        .context("debugger picture size")?
        .write_to(&mut out, image::ImageFormat::Png)
        .and_then(|()| out.flush().map_err(image::ImageError::IoError))
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(fig.drawn)
}
