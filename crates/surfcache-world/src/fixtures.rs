//! Rewrites of a real map into the layouts other games on the engine ship,
//! made from the data at hand (OpenArena's pk3 files) for tests and for
//! `scripts/world-fixtures.sh`.
//!
//! [`rewrite_map`] writes one self-contained base folder, `OUT/`:
//!
//! ```text
//! OUT/NAME.pk3dir/maps/NAME.bsp          the map, light-map lump emptied
//! OUT/NAME.pk3dir/maps/NAME/lm_0000.tga  its light maps, 24-bit TGA
//! OUT/textures/… OUT/env/… OUT/scripts/… a loose copy of every image the
//!                                        map draws and every shader script
//! ```
//!
//! so that `--base OUT` reads the map from a `.pk3dir` folder and its
//! textures as loose files, with no archive at all. The [`Layout`] says
//! how the light maps are laid out. Light maps copied at their own size
//! ([`Layout::External`], [`Layout::Deluxe`]) hold the same texels as the
//! lump, so the rewritten map draws pixel for pixel as the original does.

use std::path::{Path, PathBuf};

use crate::bsp::{Bsp, LIGHTMAP_SIZE, Lightmap};
use crate::entities::{SPAWN_CLASSES, parse_entities};
use crate::error::{FileError, WorldError};
use crate::load::{Assets, LoadOptions};

/// How a rewritten map keeps its light maps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// q3map2's `-external`: `maps/NAME/lm_NNNN.tga` beside the map, the
    /// lump empty.
    External,
    /// `-external -deluxe`: a direction map after each light map (surfaces
    /// use even files only); with `key`, the worldspawn says
    /// `"deluxeMaps" "1"`, else only the pattern tells.
    Deluxe {
        /// Write the worldspawn key.
        key: bool,
    },
    /// External light maps at `scale` times their size in either
    /// direction (each texel repeated), as games with 512² light maps ship
    /// them: the same light over more texels.
    Scaled {
        /// Times the size, 1 or more.
        scale: usize,
    },
    /// External light maps, none of them written: every light map
    /// missing.
    Missing,
}

/// Which spawn points a rewritten map keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spawns {
    /// All of them.
    All,
    /// The first only (the others' entities removed).
    One,
    /// None (every spawn entity removed).
    None,
}

/// What [`rewrite_map`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rewritten {
    /// The base folder to open.
    pub base: PathBuf,
    /// The map's name in it.
    pub map: String,
    /// Light-map files written.
    pub lightmap_files: usize,
    /// Images and scripts copied as loose files.
    pub copied: usize,
}

/// An uncompressed 24-bit TGA of `map`, top-left origin.
pub fn tga(map: &Lightmap) -> Vec<u8> {
    let (w, h) = (map.width(), map.height());
    let mut out = Vec::with_capacity(18 + w * h * 3);
    out.extend_from_slice(&[0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
    out.extend_from_slice(&(w as u16).to_le_bytes());
    out.extend_from_slice(&(h as u16).to_le_bytes());
    out.extend_from_slice(&[24, 0x20]);
    for px in map.rgb().chunks_exact(3) {
        out.extend_from_slice(&[px[2], px[1], px[0]]);
    }
    out
}

/// `map` with each texel repeated `scale` times in either direction.
fn scaled(map: &Lightmap, scale: usize) -> Lightmap {
    let (w, h) = (map.width() * scale, map.height() * scale);
    let mut rgb = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            rgb.extend_from_slice(&map.texel(x / scale, y / scale));
        }
    }
    Lightmap::new(w, h, rgb).expect("scaled sizes")
}

/// The entity text with the spawn points `keep` says, and the worldspawn
/// key `deluxeMaps` if asked.
fn rewrite_entities(text: &str, keep: Spawns, deluxe_key: bool) -> String {
    if keep == Spawns::All && !deluxe_key {
        return text.to_string();
    }
    let mut out = String::new();
    let mut spawns = 0;
    for e in parse_entities(text) {
        let class = e.classname().to_ascii_lowercase();
        if SPAWN_CLASSES.contains(&class.as_str()) {
            spawns += 1;
            let kept = match keep {
                Spawns::All => true,
                Spawns::One => spawns == 1,
                Spawns::None => false,
            };
            if !kept {
                continue;
            }
        }
        out.push_str("{\n");
        for (k, v) in &e.pairs {
            out.push_str(&format!("\"{k}\" \"{v}\"\n"));
        }
        if deluxe_key && class == "worldspawn" {
            out.push_str("\"deluxeMaps\" \"1\"\n");
        }
        out.push_str("}\n");
    }
    out
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), WorldError> {
    let io = |e| {
        WorldError::File(FileError::Io {
            path: path.to_path_buf(),
            source: e,
        })
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    std::fs::write(path, bytes).map_err(io)
}

/// Rewrites map `map` of `assets` into the base folder `out` (see the
/// module doc), its light maps laid out as `layout` says and its spawn
/// points as `spawns` says. `out` is emptied first.
pub fn rewrite_map(
    assets: &Assets,
    map: &str,
    out: &Path,
    layout: Layout,
    spawns: Spawns,
) -> Result<Rewritten, WorldError> {
    let (name, bsp) = assets.read_bsp(map)?;
    let prepared = assets.prepare(map, &LoadOptions::default())?;
    let _ = std::fs::remove_dir_all(out);
    let pack = out.join(format!("{name}.pk3dir"));

    // The light maps: out of the lump, into files.
    let mut rewritten = Bsp {
        lightmaps: Vec::new(),
        entities: rewrite_entities(
            &bsp.entities,
            spawns,
            matches!(layout, Layout::Deluxe { key: true }),
        ),
        ..bsp.clone()
    };
    let mut files = 0;
    let lm_dir = pack.join("maps").join(&name);
    for (i, lm) in bsp.lightmaps.iter().enumerate() {
        match layout {
            Layout::External => {
                write(&lm_dir.join(format!("lm_{i:04}.tga")), &tga(lm))?;
                files += 1;
            }
            Layout::Deluxe { .. } => {
                write(&lm_dir.join(format!("lm_{:04}.tga", 2 * i)), &tga(lm))?;
                let direction = Lightmap::new(
                    LIGHTMAP_SIZE,
                    LIGHTMAP_SIZE,
                    [128u8, 128, 255].repeat(LIGHTMAP_SIZE * LIGHTMAP_SIZE),
                )
                .expect("lump size");
                write(
                    &lm_dir.join(format!("lm_{:04}.tga", 2 * i + 1)),
                    &tga(&direction),
                )?;
                files += 2;
            }
            Layout::Scaled { scale } => {
                write(
                    &lm_dir.join(format!("lm_{i:04}.tga")),
                    &tga(&scaled(lm, scale.max(1))),
                )?;
                files += 1;
            }
            Layout::Missing => {}
        }
    }
    if let Layout::Deluxe { .. } = layout {
        for s in &mut rewritten.surfaces {
            if s.lightmap >= 0 {
                s.lightmap *= 2;
            }
        }
    }
    write(
        &pack.join("maps").join(format!("{name}.bsp")),
        &rewritten.to_bytes(),
    )?;

    // The images it draws (every frame of an animation) and every script,
    // as loose files.
    let search = assets.search_path();
    let mut copy: Vec<String> = search.list("scripts/", ".shader");
    copy.extend(prepared.textures.iter().filter_map(|t| t.file.clone()));
    // An animation's other frames, so that the copy animates as the
    // original does.
    copy.extend(
        prepared
            .textures
            .iter()
            .flat_map(|t| t.frames.iter().cloned()),
    );
    if let Some(sky) = &prepared.sky {
        let mut images: Vec<String> = Vec::new();
        if let Some(base) = &sky.info.far_box {
            for side in ["rt", "bk", "lf", "ft", "up", "dn"] {
                images.push(format!("{base}_{side}"));
            }
        }
        images.extend(sky.info.clouds.iter().map(|c| c.image.clone()));
        copy.extend(images.iter().filter_map(|i| assets.image_file(i)));
    }
    copy.sort();
    copy.dedup();
    for file in &copy {
        write(&out.join(file), &search.read(file)?)?;
    }
    Ok(Rewritten {
        base: out.to_path_buf(),
        map: name,
        lightmap_files: files,
        copied: copy.len(),
    })
}
