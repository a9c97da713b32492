//! The report of one map: what `surfcache inspect` prints.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::bsp::SurfaceType;
use crate::entities::SpawnPoint;
use crate::lightmaps::LightmapReport;
use crate::load::PreparedMap;

/// Surface counts by type, as stored in the file.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct SurfaceCounts {
    /// Type 1.
    pub planar: u64,
    /// Type 2.
    pub patch: u64,
    /// Type 3.
    pub triangle_soup: u64,
    /// Type 4.
    pub flare: u64,
}

/// One texture of the report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TextureRow {
    /// The shader name.
    pub name: String,
    /// The image file, if found.
    pub file: Option<String>,
    /// Width at mip 0 (the placeholder's when missing).
    pub width: u32,
    /// Height at mip 0.
    pub height: u32,
    /// Which stage of the shader gave the image, and why (the rules of
    /// `surfcache_world::shader`), with the script that defines it.
    pub base: String,
    /// `tcMod scale` of that stage.
    pub tc_scale: [f32; 2],
}

/// The sky of the report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SkyRow {
    /// The sky shader.
    pub shader: String,
    /// Polygons of the sky surfaces.
    pub polygons: u64,
    /// The far box's base name, if any.
    pub far_box: Option<String>,
    /// The cloud stage's image, if any.
    pub clouds: Option<String>,
    /// The cloud stage's `tcMod scroll` (repeats per second).
    pub scroll: [f32; 2],
}

/// Density percentiles over faces, texels per world unit.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Percentiles {
    /// 10th percentile.
    pub p10: f32,
    /// Median.
    pub p50: f32,
    /// 90th percentile.
    pub p90: f32,
    /// 99th percentile.
    pub p99: f32,
    /// Largest.
    pub max: f32,
}

/// What `surfcache inspect` reports about one map.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InspectReport {
    /// The map's name.
    pub map: String,
    /// Surfaces by type, as stored.
    pub surfaces: SurfaceCounts,
    /// Light maps stored in the file's lump.
    pub lightmaps: u64,
    /// Where the light maps the drawn surfaces use come from
    /// ([`LightmapReport::source`]).
    pub lightmap_source: String,
    /// The light maps in detail: lump and external images, sizes, deluxe
    /// direction maps skipped, missing ones.
    pub lightmap_detail: LightmapReport,
    /// The ratio of light to texels: per light-mapped face, texels at mip 0
    /// per light-map texel (about 16 for 128² light maps at q3map2's
    /// defaults, fewer where larger light maps put more light on a face).
    pub texels_per_luxel: Percentiles,
    /// Visibility clusters (0 without a PVS).
    pub clusters: u64,
    /// Leafs of the BSP tree.
    pub leafs: u64,
    /// Shaders referenced by the file.
    pub shaders: u64,
    /// Of those, how many a shader script defines.
    pub shaders_scripted: u64,
    /// Surfaces skipped: sky.
    pub skipped_sky: u64,
    /// Surfaces skipped: nodraw.
    pub skipped_nodraw: u64,
    /// Surfaces skipped: no light map.
    pub skipped_unlit: u64,
    /// Number of spawn points.
    pub spawn_points: u64,
    /// The spawn points.
    pub spawn_point_list: Vec<SpawnPoint>,
    /// Lit faces kept (convex polygons, before splitting).
    pub faces: u64,
    /// Faces that needed splitting.
    pub faces_split: u64,
    /// Pieces after splitting.
    pub pieces: u64,
    /// Largest piece `[width, height]` at mip 0.
    pub max_piece: [u32; 2],
    /// Texel area of the faces at mip 0, before splitting.
    pub texel_area_mip0_before: u64,
    /// Texel area of the pieces at mip 0.
    pub texel_area_mip0: u64,
    /// World-space polygon area (square units) before the preparation (the
    /// kept surfaces' triangles) and after it (the pieces), and where any
    /// difference went.
    pub polygon_area: crate::prepare::AreaLoss,
    /// `polygon_area.input - polygon_area.output`: 0 up to float rounding
    /// when no face loses area.
    pub polygon_area_lost: f64,
    /// Face densities.
    pub density: Percentiles,
    /// Textures used and found.
    pub textures_found: u64,
    /// Textures used and missing (placeholders stand in).
    pub textures_missing: u64,
    /// Every texture used, with its size (`file` null when missing).
    pub textures: Vec<TextureRow>,
    /// The sky, if the map has sky surfaces (drawn apart from the cache).
    pub sky: Option<SkyRow>,
    /// Shader keywords parsed and skipped, over the shaders the drawn
    /// surfaces use: keyword → shaders × uses (see `surfcache_world::shader`).
    pub shader_keywords_skipped: BTreeMap<String, u64>,
    /// Warning counts by kind.
    pub warnings: BTreeMap<String, u64>,
    /// The first warnings in full.
    pub warning_examples: Vec<String>,
    /// What the whole preparation cost (with `inspect --scene`: the scene
    /// as `run` loads it, textures decoded, illumination maps and tour
    /// built); `None` when only the preparation step ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preparation: Option<PreparationCost>,
}

/// The time and memory of preparing one map into a scene with its tour, as
/// `surfcache run` does before its first frame (the cache aside).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PreparationCost {
    /// Wall-clock seconds from opening the base folder to the tour built.
    pub seconds: f64,
    /// Of which: reading the map and the preparation step (pieces,
    /// visibility).
    pub prepare_seconds: f64,
    /// Of which: decoding the textures and building the illumination maps.
    pub scene_seconds: f64,
    /// Of which: building the camera tour.
    pub tour_seconds: f64,
    /// CPU seconds (user + system, all threads) of the process when the
    /// tour is built: the figure that load on a shared machine does not
    /// inflate (`None` where it cannot be read).
    pub cpu_seconds: Option<f64>,
    /// The process's peak resident memory when the tour is built, MB
    /// (`VmHWM` of `/proc/self/status`; `None` where it cannot be read).
    pub peak_rss_mb: Option<f64>,
    /// Light samples of all illumination maps (2 bytes each).
    pub light_samples: u64,
    /// Texels of all decoded textures with their mip chains (2 bytes each).
    pub texture_texels: u64,
    /// What the tour's stops were made from.
    pub tour_made_from: Option<crate::tour::TourSource>,
    /// The tour's stops.
    pub tour_stops: u64,
}

impl PreparationCost {
    /// Fills [`light_samples`](Self::light_samples) and
    /// [`texture_texels`](Self::texture_texels) from a loaded scene.
    pub fn count_scene(&mut self, scene: &crate::Scene) {
        self.light_samples = scene
            .illumination
            .iter()
            .map(|l| l.samples().len() as u64)
            .sum();
        self.texture_texels = scene
            .textures
            .iter()
            .flat_map(|t| t.texture.levels())
            .map(|l| l.texels().len() as u64)
            .sum();
    }

    /// The process's CPU time so far, user + system, in seconds (Linux's
    /// `/proc/self/stat`, in clock ticks taken as the usual 100 a second;
    /// `None` on other systems or if it cannot be read).
    pub fn cpu_seconds() -> Option<f64> {
        let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
        // The command name may hold spaces: fields are counted after it.
        let rest = &stat[stat.rfind(')')? + 1..];
        let mut fields = rest.split_whitespace().skip(11);
        let user: u64 = fields.next()?.parse().ok()?;
        let system: u64 = fields.next()?.parse().ok()?;
        Some((user + system) as f64 / 100.0)
    }

    /// The process's peak resident set size so far, in bytes (Linux's
    /// `VmHWM`; `None` on other systems or if it cannot be read).
    pub fn peak_rss_bytes() -> Option<u64> {
        let status = std::fs::read_to_string("/proc/self/status").ok()?;
        let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
        let kb: u64 = line
            .trim_start_matches("VmHWM:")
            .trim()
            .trim_end_matches("kB")
            .trim()
            .parse()
            .ok()?;
        Some(kb * 1024)
    }
}

fn percentile(sorted: &[f32], q: f64) -> f32 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i]
}

impl Percentiles {
    /// The percentiles of `values` (all 0 when empty).
    pub fn of(values: &[f32]) -> Percentiles {
        let mut d = values.to_vec();
        d.sort_by(f32::total_cmp);
        Percentiles {
            p10: percentile(&d, 0.10),
            p50: percentile(&d, 0.50),
            p90: percentile(&d, 0.90),
            p99: percentile(&d, 0.99),
            max: d.last().copied().unwrap_or(0.0),
        }
    }
}

impl InspectReport {
    /// Builds the report of a prepared map.
    pub fn new(m: &PreparedMap, shaders_scripted: u64) -> InspectReport {
        let mut surfaces = SurfaceCounts::default();
        for s in &m.bsp.surfaces {
            match s.surface_type {
                SurfaceType::Planar => surfaces.planar += 1,
                SurfaceType::Patch => surfaces.patch += 1,
                SurfaceType::TriangleSoup => surfaces.triangle_soup += 1,
                SurfaceType::Flare => surfaces.flare += 1,
                SurfaceType::Bad => {}
            }
        }
        let max_piece = m.pieces.iter().fold([0, 0], |[w, h], p| {
            [w.max(p.rect.width), h.max(p.rect.height)]
        });
        let row = |t: &crate::load::TextureInfo| TextureRow {
            name: t.name.clone(),
            file: t.file.clone(),
            width: t.width,
            height: t.height,
            base: t.base.clone(),
            tc_scale: t.tc_scale,
        };
        InspectReport {
            map: m.name.clone(),
            surfaces,
            lightmaps: m.bsp.lightmaps.len() as u64,
            lightmap_source: m.lightmaps.report.source().to_string(),
            lightmap_detail: m.lightmaps.report.clone(),
            texels_per_luxel: Percentiles::of(&m.stats.texels_per_luxel),
            clusters: m
                .bsp
                .visibility
                .as_ref()
                .map_or(0, |v| v.num_clusters as u64),
            leafs: m.bsp.leafs.len() as u64,
            shaders: m.bsp.shaders.len() as u64,
            shaders_scripted,
            skipped_sky: m.stats.skipped_sky,
            skipped_nodraw: m.stats.skipped_nodraw,
            skipped_unlit: m.stats.skipped_unlit,
            spawn_points: m.spawn_points.len() as u64,
            spawn_point_list: m.spawn_points.clone(),
            faces: m.stats.faces,
            faces_split: m.stats.faces_split,
            pieces: m.pieces.len() as u64,
            max_piece,
            texel_area_mip0_before: m.stats.texel_area_before,
            texel_area_mip0: m.pieces.iter().map(|p| p.rect.area()).sum(),
            polygon_area: m.stats.area,
            polygon_area_lost: m.stats.area.lost(),
            density: Percentiles::of(&m.stats.densities),
            textures_found: m.textures.iter().filter(|t| t.file.is_some()).count() as u64,
            textures_missing: m.textures.iter().filter(|t| t.file.is_none()).count() as u64,
            textures: m.textures.iter().map(row).collect(),
            sky: m.sky.as_ref().map(|k| SkyRow {
                shader: k.shader.clone(),
                polygons: k.polygons.len() as u64,
                far_box: k.info.far_box.clone(),
                clouds: k.info.clouds.as_ref().map(|c| c.image.clone()),
                scroll: k.info.clouds.as_ref().map_or([0.0; 2], |c| c.scroll),
            }),
            shader_keywords_skipped: m.skipped_keywords.clone(),
            warnings: m.warnings.by_name(),
            warning_examples: m.warnings.examples.clone(),
            preparation: None,
        }
    }

    /// The report as text for a person: one step per part of the report,
    /// in the order printed.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        self.write_file_counts(&mut s);
        self.write_lightmaps(&mut s);
        self.write_geometry(&mut s);
        self.write_textures(&mut s);
        self.write_sky(&mut s);
        self.write_preparation(&mut s);
        self.write_warnings(&mut s);
        s
    }

    /// The map, its surfaces by type, those skipped, the light maps in the
    /// lump, clusters and leafs.
    fn write_file_counts(&self, s: &mut String) {
        use std::fmt::Write;
        let _ = writeln!(s, "map {}", self.map);
        let c = &self.surfaces;
        let _ = writeln!(
            s,
            "surfaces: {} planar, {} patch, {} triangle soup, {} flare",
            c.planar, c.patch, c.triangle_soup, c.flare
        );
        let _ = writeln!(
            s,
            "skipped: {} sky, {} nodraw, {} unlit",
            self.skipped_sky, self.skipped_nodraw, self.skipped_unlit
        );
        let _ = writeln!(
            s,
            "light maps: {}   clusters: {}   leafs: {}",
            self.lightmaps, self.clusters, self.leafs
        );
    }

    /// Where the light maps come from, and the ratio of light to texels.
    fn write_lightmaps(&self, s: &mut String) {
        use std::fmt::Write;
        let l = &self.lightmap_detail;
        let sizes: Vec<String> = l.sizes.iter().map(|(k, v)| format!("{v} of {k}")).collect();
        let deluxe = match l.deluxe {
            Some(crate::lightmaps::Deluxe::WorldspawnKey) => format!(
                "; deluxe (worldspawn deluxeMaps): {} direction maps skipped",
                l.direction_maps
            ),
            Some(crate::lightmaps::Deluxe::Pattern) => format!(
                "; deluxe (even indices only): {} direction maps skipped",
                l.direction_maps
            ),
            None => String::new(),
        };
        let _ = writeln!(
            s,
            "light maps used: {} from {} ({} in the lump, {} external images found, {} read; {}), {} missing{deluxe}",
            l.used,
            self.lightmap_source,
            l.lump,
            l.external_files,
            l.external_read,
            if sizes.is_empty() {
                "no sizes".to_string()
            } else {
                sizes.join(", ")
            },
            l.missing
        );
        let t = &self.texels_per_luxel;
        let _ = writeln!(
            s,
            "light to texels (texels per light-map texel): p10 {:.2}  p50 {:.2}  p90 {:.2}",
            t.p10, t.p50, t.p90
        );
    }

    /// Shaders, faces and pieces, texel and polygon area, densities.
    fn write_geometry(&self, s: &mut String) {
        use std::fmt::Write;
        let mb = |t: u64| t as f64 / 1e6;
        let _ = writeln!(
            s,
            "shaders: {} ({} scripted)",
            self.shaders, self.shaders_scripted
        );
        let _ = writeln!(
            s,
            "faces: {} lit, {} split -> {} pieces, largest {}x{}",
            self.faces, self.faces_split, self.pieces, self.max_piece[0], self.max_piece[1]
        );
        let _ = writeln!(
            s,
            "texel area at mip 0: {:.1} M before splitting, {:.1} M after",
            mb(self.texel_area_mip0_before),
            mb(self.texel_area_mip0)
        );
        let a = &self.polygon_area;
        let _ = writeln!(
            s,
            "polygon area, square world units: {:.0} before, {:.0} after; lost {:.3} ({:.3} out of range, {:.3} degenerate, {:.3} unmapped, {:.3} in dropped faces){}",
            a.input,
            a.output,
            a.accounted(),
            a.bad,
            a.degenerate,
            a.unmapped,
            a.dropped_faces,
            a.remainder_clause()
        );
        let d = &self.density;
        let _ = writeln!(
            s,
            "density (texels/unit): p10 {:.2}  p50 {:.2}  p90 {:.2}  p99 {:.2}  max {:.2}",
            d.p10, d.p50, d.p90, d.p99, d.max
        );
    }

    /// Spawn points, and every texture with its image and stage.
    fn write_textures(&self, s: &mut String) {
        use std::fmt::Write;
        let _ = writeln!(s, "spawn points: {}", self.spawn_points);
        let _ = writeln!(
            s,
            "textures: {} found, {} missing",
            self.textures_found, self.textures_missing
        );
        for t in &self.textures {
            let scale = if t.tc_scale == [1.0, 1.0] {
                String::new()
            } else {
                format!(", tcMod scale {} {}", t.tc_scale[0], t.tc_scale[1])
            };
            match &t.file {
                Some(f) => {
                    let _ = writeln!(s, "  {:>4}x{:<4} {}", t.width, t.height, t.name);
                    let _ = writeln!(s, "            {f}: {}{scale}", t.base);
                }
                None => {
                    let _ = writeln!(s, "  missing   {}", t.name);
                    let _ = writeln!(s, "            {}{scale}", t.base);
                }
            }
        }
    }

    /// The sky, and the shader keywords skipped.
    fn write_sky(&self, s: &mut String) {
        use std::fmt::Write;
        match &self.sky {
            Some(k) => {
                let _ = writeln!(
                    s,
                    "sky: {} ({} polygons), far box {}, clouds {} scrolling {} {} per second",
                    k.shader,
                    k.polygons,
                    k.far_box.as_deref().unwrap_or("none"),
                    k.clouds.as_deref().unwrap_or("none"),
                    k.scroll[0],
                    k.scroll[1]
                );
            }
            None => {
                let _ = writeln!(s, "sky: none");
            }
        }
        if !self.shader_keywords_skipped.is_empty() {
            let list: Vec<String> = self
                .shader_keywords_skipped
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect();
            let _ = writeln!(s, "shader keywords skipped: {}", list.join(", "));
        }
    }

    /// What the preparation cost (with `inspect --scene`).
    fn write_preparation(&self, s: &mut String) {
        use std::fmt::Write;
        if let Some(c) = &self.preparation {
            let _ = writeln!(
                s,
                "preparation: {:.2} s ({:.2} s prepare, {:.2} s textures and light, {:.2} s tour; {} CPU), peak memory {}, {:.1} M light samples, {:.1} M texture texels",
                c.seconds,
                c.prepare_seconds,
                c.scene_seconds,
                c.tour_seconds,
                c.cpu_seconds
                    .map_or("unknown".to_string(), |t| format!("{t:.2} s")),
                c.peak_rss_mb
                    .map_or("unknown".to_string(), |m| format!("{m:.0} MB")),
                c.light_samples as f64 / 1e6,
                c.texture_texels as f64 / 1e6
            );
            if let Some(from) = c.tour_made_from {
                let _ = writeln!(s, "tour: {} stops made from {from}", c.tour_stops);
            }
        }
    }

    /// Warning counts and the first warnings in full.
    fn write_warnings(&self, s: &mut String) {
        use std::fmt::Write;
        if self.warnings.is_empty() {
            let _ = writeln!(s, "warnings: none");
        } else {
            let list = crate::warnings::explain_counts(
                self.warnings.iter().map(|(k, &v)| (k.as_str(), v)),
            );
            let _ = writeln!(s, "warnings: {list}");
            for w in &self.warning_examples {
                let _ = writeln!(s, "  {w}");
            }
        }
    }
}
