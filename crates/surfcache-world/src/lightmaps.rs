//! A map's light maps: in its lump, or images beside it.
//!
//! OpenArena's maps keep their light maps in the file: lump 14, records of
//! 128 × 128 RGB8, and a surface's light-map index counts records. Maps
//! compiled by q3map2 with `-external` (as other games on the engine ship
//! them, usually at 512 × 512 or 1024 × 1024) leave that lump empty and
//! write `maps/NAME/lm_0000.tga`, `lm_0001.tga`, … beside the map; the
//! index then counts files. [`resolve`] looks a surface's index up the way
//! engines do:
//!
//! 1. an index below the lump's record count is that record;
//! 2. any other index `i` is the image `maps/NAME/lm_{i:04}` with the first
//!    of `.tga`, `.png`, `.jpg` that exists, in the search path, or, for a
//!    `.bsp` given as a file on disk, in the folder `NAME/` beside it first;
//! 3. an index that neither finds is *missing*: its surfaces are lit flat,
//!    at the engine's identity light (the texture unchanged), with one
//!    [`Warning::MissingLightmap`] that names the files looked for. A file
//!    that is damaged, or declares more pixels than its size can hold
//!    compressed ([`MAX_EXPANSION`]), is [`Warning::BadLightmap`] and lit
//!    the same way.
//!
//! Quake 3 itself draws an external light map through a shader: q3map2
//! writes a shader for such a surface whose light stage is
//! `map maps/NAME/lm_NNNN.tga` with `tcGen lightmap` in place of `map
//! $lightmap` (the surface's index then says vertex light). Such a shader's
//! light map ([`crate::shader::ShaderInfo::lightmap_image`]) is looked up
//! the same way, by its file name, its extension not trusted, and lights
//! the surface ([`resolve_named`]).
//!
//! An external image may have any size, square or not: each is read at its
//! own, since the vertices' light-map coordinates run 0..1 across it. That
//! is also how a shader's `q3map_lightmapSize` and the worldspawn's
//! `_lightmapscale` are honoured: q3map2 bakes both into the images' sizes
//! and the vertices' coordinates, so reading each image at its own size
//! reads them as the compiler wrote them.
//!
//! # Deluxe maps
//!
//! q3map2's `-deluxe` interleaves a *direction map* (the dominant light
//! direction per texel, for bump mapping) after each light map, in the lump
//! or in the files: surfaces then use only even indices and there are twice
//! as many maps. As engines do, a map is read as deluxe when its worldspawn
//! says so (`"deluxeMaps" "1"`; `"0"` says it is not), else when the
//! pattern holds: an even number of maps, two or more, and every index a
//! surface uses even ([`Deluxe`]). Direction maps are never read (a
//! surface cache of diffuse × light has no use for them) and are counted in
//! [`LightmapReport::direction_maps`].

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::Serialize;
use surfcache_texels::decode::{self, DecodeError, ImageFormat};

use crate::bsp::{Bsp, Lightmap};
use crate::entities::Entity;
use crate::error::ImageError;
use crate::files::{SearchPath, read_file_capped};
use crate::warnings::{Warning, Warnings};

/// The first key of the light maps that shaders name: above every index a
/// file can hold (a non-negative `i32`).
pub const NAMED_KEYS: u32 = 1 << 31;

/// The extensions an external light map is looked up with, in order.
pub const EXTENSIONS: [&str; 3] = ["tga", "png", "jpg"];

/// The most decoded bytes an image may declare per byte of its file, above
/// a first mebibyte: more than any of the three formats compresses real
/// light (PNG's deflate tops out near 1032:1), so a header that claims more
/// is refused before the pixels are allocated.
pub const MAX_EXPANSION: u64 = 1100;

/// Why a map is read as deluxe.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Deluxe {
    /// The worldspawn's `deluxeMaps` key says so.
    WorldspawnKey,
    /// Every index used is even and there are twice as many maps.
    Pattern,
}

/// What [`resolve`] found, for `inspect`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LightmapReport {
    /// Light maps in the file's lump.
    pub lump: u64,
    /// External light-map images found beside the map (every
    /// `maps/NAME/lm_NNNN` file, read or not).
    pub external_files: u64,
    /// External images read (the light maps surfaces use).
    pub external_read: u64,
    /// Distinct light-map indices the drawn surfaces use.
    pub used: u64,
    /// `None`: not deluxe; else why it is read as deluxe.
    pub deluxe: Option<Deluxe>,
    /// Direction maps skipped (deluxe maps only).
    pub direction_maps: u64,
    /// Light maps used but missing or unreadable (lit flat).
    pub missing: u64,
    /// Light maps used, by size (`"128x128"` → count).
    pub sizes: BTreeMap<String, u64>,
}

impl LightmapReport {
    /// Where the light maps come from, in a few words.
    pub fn source(&self) -> &'static str {
        match (self.lump > 0, self.external_read > 0) {
            (_, _) if self.used == 0 => "none used",
            (true, false) => "the file's lump",
            (false, true) => "external images",
            (true, true) => "the lump and external images",
            (false, false) => "missing",
        }
    }
}

/// The light maps of one map, by a surface's light-map index.
#[derive(Clone, Debug, Default)]
pub struct LightmapSet {
    /// Found light maps by key: a surface's index (a map, not a vector:
    /// indices come from the file and may be far apart), or for those a
    /// shader names, [`NAMED_KEYS`] and up.
    maps: BTreeMap<u32, Lightmap>,
    /// Light maps a shader names: file name as written → key.
    named: BTreeMap<String, u32>,
    /// What was found.
    pub report: LightmapReport,
}

impl LightmapSet {
    /// The light map of index `i`, if it was found (`None` also for indices
    /// no drawn surface uses).
    pub fn get(&self, i: i32) -> Option<&Lightmap> {
        u32::try_from(i).ok().and_then(|i| self.maps.get(&i))
    }

    /// The light map of key `key` (an index, or a shader's light map's key,
    /// [`LightmapSet::named_key`]), if found.
    pub fn get_key(&self, key: u32) -> Option<&Lightmap> {
        self.maps.get(&key)
    }

    /// The key of the light map a shader names, if it was found.
    pub fn named_key(&self, image: &str) -> Option<u32> {
        self.named.get(image).copied()
    }

    /// Whether any light map was found.
    pub fn any(&self) -> bool {
        !self.maps.is_empty()
    }
}

/// Where to look for a map's external light maps.
#[derive(Clone, Copy, Debug)]
pub struct LightmapPlace<'a> {
    /// The map's name (`maps/NAME/lm_0000.tga`).
    pub name: &'a str,
    /// The search path.
    pub search: &'a SearchPath,
    /// For a `.bsp` read from disk, the folder it lies in (its light maps
    /// are then looked for in `DIR/NAME/` first).
    pub beside: Option<&'a Path>,
}

impl LightmapPlace<'_> {
    /// Every external light-map index present, from the file names.
    fn present(&self) -> BTreeSet<u32> {
        let index_of = |file: &str| -> Option<u32> {
            let (stem, ext) = file.rsplit_once('.')?;
            let digits = stem.strip_prefix("lm_")?;
            let ok = EXTENSIONS.iter().any(|e| e.eq_ignore_ascii_case(ext))
                && digits.len() >= 4
                && digits.bytes().all(|c| c.is_ascii_digit());
            ok.then(|| digits.parse().ok()).flatten()
        };
        let prefix = format!("maps/{}/", self.name);
        let mut out: BTreeSet<u32> = self
            .search
            .list(&prefix, "")
            .iter()
            .filter_map(|p| index_of(p.strip_prefix(&prefix.to_ascii_lowercase())?))
            .collect();
        if let Some(dir) = self.beside
            && let Ok(rd) = std::fs::read_dir(dir.join(self.name))
        {
            for e in rd.flatten() {
                if let Some(i) = index_of(&e.file_name().to_string_lossy().to_ascii_lowercase()) {
                    out.insert(i);
                }
            }
        }
        out
    }

    /// The file names looked up for index `i`, in order.
    fn candidates(&self, i: u32) -> Vec<String> {
        EXTENSIONS
            .iter()
            .map(|ext| format!("maps/{}/lm_{i:04}.{ext}", self.name))
            .collect()
    }

    /// The file names looked up for an image a shader names (its extension
    /// not trusted), in order.
    fn named_candidates(image: &str) -> Vec<String> {
        let image = image.replace('\\', "/");
        let stem = match image.rfind('.') {
            Some(dot) if !image[dot..].contains('/') => &image[..dot],
            _ => &image,
        };
        EXTENSIONS
            .iter()
            .map(|ext| format!("{stem}.{ext}"))
            .collect()
    }

    /// Reads the first of `candidates` that exists: its name as shown and
    /// its bytes; `Ok(None)` when none exists.
    fn read(&self, candidates: &[String]) -> Result<Option<(String, Vec<u8>)>, ImageError> {
        let cap = self.search.limits().max_file_bytes;
        for file in candidates {
            if let Some(dir) = self.beside {
                let rel = file.strip_prefix("maps/").unwrap_or(file);
                let path: PathBuf = dir.join(rel);
                if path.is_file() {
                    let bytes = read_file_capped(&path, cap)?;
                    return Ok(Some((path.display().to_string(), bytes)));
                }
            }
            if self.search.contains(file) {
                return Ok(Some((file.clone(), self.search.read(file)?)));
            }
        }
        Ok(None)
    }
}

/// Decodes one external light-map image (`file` names it in errors).
pub fn decode_lightmap(file: &str, bytes: &[u8]) -> Result<Lightmap, ImageError> {
    let format = file
        .rsplit_once('.')
        .and_then(|(_, ext)| ImageFormat::from_extension(ext))
        .ok_or_else(|| ImageError::UnknownType {
            file: file.to_string(),
        })?;
    let err = |error| ImageError::Decode {
        file: file.to_string(),
        error,
    };
    let (w, h) = decode::image_size(bytes, Some(format)).map_err(err)?;
    let declared = u64::from(w) * u64::from(h) * 3;
    let justified = (1 << 20) + MAX_EXPANSION * bytes.len() as u64;
    if declared > justified {
        return Err(err(DecodeError::TooLarge {
            message: format!(
                "{w}x{h} declared by a file of {} bytes, more than it can hold compressed",
                bytes.len()
            ),
        }));
    }
    let (w, h, rgb) = decode::decode_rgb8(bytes, Some(format)).map_err(err)?;
    Ok(Lightmap::new(w as usize, h as usize, rgb).expect("the decoder's RGB8 rows are w x h x 3"))
}

/// The worldspawn's say on deluxe maps: `Some(true)` for `deluxeMaps` ≥ 1,
/// `Some(false)` for 0, `None` when absent or not a number.
pub fn deluxe_key(entities: &[Entity]) -> Option<bool> {
    let world = entities
        .iter()
        .find(|e| e.classname().eq_ignore_ascii_case("worldspawn"))?;
    let v: i64 = world.get("deluxeMaps")?.trim().parse().ok()?;
    Some(v >= 1)
}

/// Resolves the light-map indices `used` (those of the surfaces that are
/// drawn) as the module doc says, counting what is missing in `warnings`.
pub fn resolve(
    bsp: &Bsp,
    used: &BTreeSet<u32>,
    deluxe_key: Option<bool>,
    place: LightmapPlace<'_>,
    warnings: &mut Warnings,
) -> LightmapSet {
    let lump = bsp.lightmaps.len();
    let mut report = LightmapReport {
        lump: lump as u64,
        used: used.len() as u64,
        ..LightmapReport::default()
    };
    let needs_files = used.iter().any(|&i| i as usize >= lump);
    let present = if needs_files {
        place.present()
    } else {
        BTreeSet::new()
    };
    report.external_files = present.len() as u64;
    // Maps in all: the lump's records, then the files' indices past them.
    let total = present
        .iter()
        .filter(|&&i| i as usize >= lump)
        .count()
        .saturating_add(lump);
    let all_even = used.iter().all(|&i| i % 2 == 0);
    report.deluxe = match deluxe_key {
        Some(true) => Some(Deluxe::WorldspawnKey),
        Some(false) => None,
        None => (total >= 2 && total % 2 == 0 && all_even && !used.is_empty())
            .then_some(Deluxe::Pattern),
    };
    if report.deluxe.is_some() {
        report.direction_maps = (total / 2) as u64;
    }
    let mut maps: BTreeMap<u32, Lightmap> = BTreeMap::new();
    for &i in used {
        let mut slot = None;
        if (i as usize) < lump {
            slot = Some(bsp.lightmaps[i as usize].clone());
        } else {
            match place.read(&place.candidates(i)) {
                Ok(Some((file, bytes))) => match decode_lightmap(&file, &bytes) {
                    Ok(map) => {
                        report.external_read += 1;
                        slot = Some(map);
                    }
                    Err(e) => warnings.add(Warning::BadLightmap, || {
                        format!("light map {i}: {e}; its surfaces are lit flat")
                    }),
                },
                Ok(None) => warnings.add(Warning::MissingLightmap, || {
                    format!(
                        "light map {i}: not in the file's lump ({lump} light maps) nor found as {}; its surfaces are lit flat",
                        place.candidates(i).join(", ")
                    )
                }),
                Err(e) => warnings.add(Warning::BadLightmap, || {
                    format!("light map {i}: {e}; its surfaces are lit flat")
                }),
            }
        }
        match slot {
            Some(m) => {
                *report
                    .sizes
                    .entry(format!("{}x{}", m.width(), m.height()))
                    .or_insert(0) += 1;
                maps.insert(i, m);
            }
            None => report.missing += 1,
        }
    }
    LightmapSet {
        maps,
        named: BTreeMap::new(),
        report,
    }
}

/// Adds to `set` the light maps that the shaders of drawn surfaces name
/// (`images`, as written; see the module doc), each under a key from
/// [`NAMED_KEYS`] up, counting what is missing in `warnings`.
pub fn resolve_named(
    set: &mut LightmapSet,
    images: &BTreeSet<String>,
    place: LightmapPlace<'_>,
    warnings: &mut Warnings,
) {
    for (k, image) in images.iter().enumerate() {
        let key = NAMED_KEYS + k as u32;
        let candidates = LightmapPlace::named_candidates(image);
        let found = match place.read(&candidates) {
            Ok(Some((file, bytes))) => match decode_lightmap(&file, &bytes) {
                Ok(map) => Some(map),
                Err(e) => {
                    warnings.add(Warning::BadLightmap, || {
                        format!("light map {image}: {e}; its surfaces are lit flat")
                    });
                    None
                }
            },
            Ok(None) => {
                warnings.add(Warning::MissingLightmap, || {
                    format!(
                        "light map {image} of a shader: not found as {}; its surfaces are lit flat",
                        candidates.join(", ")
                    )
                });
                None
            }
            Err(e) => {
                warnings.add(Warning::BadLightmap, || {
                    format!("light map {image}: {e}; its surfaces are lit flat")
                });
                None
            }
        };
        set.report.used += 1;
        match found {
            Some(m) => {
                set.report.external_read += 1;
                *set.report
                    .sizes
                    .entry(format!("{}x{}", m.width(), m.height()))
                    .or_insert(0) += 1;
                set.maps.insert(key, m);
                set.named.insert(image.clone(), key);
            }
            None => set.report.missing += 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tga(w: u16, h: u16, rgb: [u8; 3]) -> Vec<u8> {
        let mut out = vec![0u8, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0];
        out.extend_from_slice(&w.to_le_bytes());
        out.extend_from_slice(&h.to_le_bytes());
        out.extend_from_slice(&[24, 0x20]);
        let bgr = [rgb[2], rgb[1], rgb[0]];
        out.extend(std::iter::repeat_n(bgr, usize::from(w) * usize::from(h)).flatten());
        out
    }

    fn surfaces(indices: &[i32]) -> Bsp {
        let mut bsp = Bsp::default();
        for &i in indices {
            bsp.surfaces.push(crate::bsp::BspSurface {
                shader: 0,
                fog: -1,
                surface_type: crate::bsp::SurfaceType::Planar,
                first_vertex: 0,
                num_vertices: 0,
                first_index: 0,
                num_indexes: 0,
                lightmap: i,
                lightmap_origin_xy: [0; 2],
                lightmap_size: [0; 2],
                lightmap_origin: glam::Vec3::ZERO,
                lightmap_vecs: [glam::Vec3::ZERO; 3],
                patch_width: 0,
                patch_height: 0,
            });
        }
        bsp
    }

    fn used(bsp: &Bsp) -> BTreeSet<u32> {
        bsp.surfaces
            .iter()
            .filter_map(|s| u32::try_from(s.lightmap).ok())
            .collect()
    }

    #[test]
    fn external_files_of_any_size_deluxe_by_pattern_or_key_and_missing_ones_named() {
        let dir = std::env::temp_dir().join(format!("surfcache-lm-{}", std::process::id()));
        let lm = dir.join("maps/m");
        std::fs::create_dir_all(&lm).unwrap();
        // Four files: light, direction, light, direction; one a PNG-less
        // 512 x 256 TGA.
        std::fs::write(lm.join("lm_0000.tga"), tga(512, 256, [10, 20, 30])).unwrap();
        std::fs::write(lm.join("lm_0001.tga"), tga(4, 4, [128, 128, 255])).unwrap();
        std::fs::write(lm.join("lm_0002.tga"), tga(128, 128, [40, 50, 60])).unwrap();
        std::fs::write(lm.join("lm_0003.tga"), tga(4, 4, [128, 128, 255])).unwrap();
        let search = SearchPath::open(&dir).unwrap();
        let place = LightmapPlace {
            name: "m",
            search: &search,
            beside: None,
        };
        let bsp = surfaces(&[0, 2, 2, -3]);
        let mut w = Warnings::default();
        let set = resolve(&bsp, &used(&bsp), None, place, &mut w);
        assert_eq!(w.total(), 0, "{w:?}");
        assert_eq!(set.report.deluxe, Some(Deluxe::Pattern));
        assert_eq!(
            (
                set.report.external_files,
                set.report.external_read,
                set.report.direction_maps
            ),
            (4, 2, 2)
        );
        let m0 = set.get(0).unwrap();
        assert_eq!(
            (m0.width(), m0.height(), m0.texel(511, 255)),
            (512, 256, [10, 20, 30])
        );
        assert_eq!(set.get(2).unwrap().texel(0, 0), [40, 50, 60]);
        assert!(set.get(1).is_none() && set.get(-3).is_none());
        assert_eq!(set.report.source(), "external images");
        // The key says no: not deluxe, whatever the pattern.
        let set = resolve(&bsp, &used(&bsp), Some(false), place, &mut w);
        assert_eq!((set.report.deluxe, set.report.direction_maps), (None, 0));
        // An odd index breaks the pattern; index 6 is missing: lit flat,
        // the files looked for named.
        let bsp = surfaces(&[0, 1, 6]);
        let set = resolve(&bsp, &used(&bsp), None, place, &mut w);
        assert_eq!(set.report.deluxe, None);
        assert_eq!(
            (set.report.missing, w.count(Warning::MissingLightmap)),
            (1, 1)
        );
        assert!(set.get(6).is_none());
        let msg = &w.examples[0];
        for f in [
            "maps/m/lm_0006.tga",
            "maps/m/lm_0006.png",
            "maps/m/lm_0006.jpg",
        ] {
            assert!(msg.contains(f), "{msg}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn damaged_and_absurd_images_are_errors_not_allocations() {
        // A header claiming 4096 x 4096 in 18 bytes.
        let mut absurd = tga(1, 1, [0; 3]);
        absurd[12..16].copy_from_slice(&[0, 16, 0, 16]);
        absurd.truncate(18);
        let e = decode_lightmap("maps/m/lm_0000.tga", &absurd).unwrap_err();
        assert!(
            matches!(
                e,
                ImageError::Decode {
                    error: DecodeError::TooLarge { .. },
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(e.to_string().starts_with("maps/m/lm_0000.tga: "), "{e}");
        let e = decode_lightmap("maps/m/lm_0000.tga", &tga(8, 8, [1; 3])[..30]).unwrap_err();
        assert!(matches!(e, ImageError::Decode { .. }), "{e:?}");
        let e = decode_lightmap("maps/m/lm_0000.bmp", b"BM").unwrap_err();
        assert!(matches!(e, ImageError::UnknownType { .. }), "{e:?}");
        assert_eq!(
            deluxe_key(&crate::entities::parse_entities(
                r#"{ "classname" "worldspawn" "deluxeMaps" "1" }"#
            )),
            Some(true)
        );
    }
}
