//! Loading a map: search path → `.bsp` → textures → pieces → scene.
//!
//! [`Assets`] holds what several maps share: the search path, the parsed
//! shader scripts and a cache of texture sizes and decoded textures.
//! [`Assets::prepare`] runs the preparation step on one map without
//! decoding any image ([`PreparedMap`], what `inspect` reports);
//! [`Assets::load_scene`] goes on to decode the textures and build the
//! illumination maps.

use std::collections::HashMap;
use std::io::Cursor;
use std::ops::Range;
use std::path::Path;
use std::sync::{Arc, Mutex};

use glam::{DVec2, DVec3, Vec3};
use rayon::prelude::*;
use surfcache_texels::Texture;

use crate::bsp::{Bsp, LIGHTMAP_SIZE, SURF_NODRAW, SURF_NOLIGHTMAP, SURF_SKY, SurfaceType};
use crate::entities::{SpawnPoint, parse_entities, spawn_points};
use crate::error::WorldError;
use crate::files::{ReadLimits, SearchPath, read_file_capped};
use crate::illumination::{self, LightLookup};
use crate::patch::{PatchVertex, tessellate};
use crate::prepare::{self, AreaLoss, DensityMode, PVert, Warnings};
use crate::scene::{
    Child, Piece, Plane, Scene, SceneTexture, Sky, SkyClouds, TextureId, VisLeaf, VisNode,
    Visibility,
};
use crate::shader::{ShaderInfo, ShaderTable, SkyInfo};
use crate::solid::Solid;

/// The default base folder: where Debian's OpenArena packages put their
/// pk3 files.
pub const DEFAULT_BASE: &str = "/usr/share/games/openarena/baseoa";

/// The environment variable that overrides [`DEFAULT_BASE`].
pub const BASE_ENV: &str = "SURFCACHE_BASE";

/// The size of the checker that stands in for a missing texture.
pub const PLACEHOLDER_SIZE: u32 = 128;

/// The base folder to use: `explicit` if given, else `$SURFCACHE_BASE`,
/// else [`DEFAULT_BASE`] if it exists.
pub fn default_base(explicit: Option<&Path>) -> Option<std::path::PathBuf> {
    if let Some(p) = explicit {
        return Some(p.to_path_buf());
    }
    if let Some(v) = std::env::var_os(BASE_ENV)
        && !v.is_empty()
    {
        return Some(v.into());
    }
    let d = Path::new(DEFAULT_BASE);
    d.is_dir().then(|| d.to_path_buf())
}

/// How to load a map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadOptions {
    /// Keep the map's texel density or re-map to an ideal one.
    ///
    /// Default value: [`DensityMode::Native`].
    pub density: DensityMode,
    /// The largest texel density, in texels per world unit along either
    /// texture axis, that a face may have; above it the mapping counts as
    /// broken and is clamped (a warning).
    ///
    /// Default value: 16.
    pub max_density: f32,
    /// Build illumination maps ([`Scene::illumination`]).
    ///
    /// Default value: true.
    pub illumination: bool,
    /// Keep the surfaces that have no light map (vertex-lit models and
    /// terrain, `surfaceparm nolightmap` shaders: liquids, glass, trims) as
    /// pieces lit by their vertex colours, as Quake 3 draws them; leaving
    /// them out leaves holes where nothing stands behind them. Maps with no
    /// light map at all (oa_ctf2) keep them whatever this says, or they
    /// would be empty.
    ///
    /// Default value: true (false: the article's strict rule, no light map,
    /// no cached surface).
    pub vertex_lit: bool,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            density: DensityMode::Native,
            max_density: 16.0,
            illumination: true,
            vertex_lit: true,
        }
    }
}

impl LoadOptions {
    fn check(&self) -> Result<(), WorldError> {
        if self.max_density.is_nan() || self.max_density <= 0.0 || !self.max_density.is_finite() {
            return Err(WorldError::Option(format!(
                "max_density {} must be positive",
                self.max_density
            )));
        }
        if let DensityMode::Ideal(d) = self.density
            && !(d > 0.0 && d <= self.max_density)
        {
            return Err(WorldError::Option(format!(
                "ideal density {d} must be in (0, max_density = {}]",
                self.max_density
            )));
        }
        Ok(())
    }
}

/// A texture as the preparation sees it: its name and size.
#[derive(Clone, Debug, PartialEq)]
pub struct TextureInfo {
    /// The shader name.
    pub name: String,
    /// The image file found (`None`: missing, a placeholder stands in).
    pub file: Option<String>,
    /// Why that image: which stage of the shader it is (see
    /// [`crate::shader`]), and the script that defines the shader.
    pub base: String,
    /// `tcMod scale` of the base stage (1, 1 when absent).
    pub tc_scale: [f32; 2],
    /// Width at mip 0.
    pub width: u32,
    /// Height at mip 0.
    pub height: u32,
}

/// What the preparation counted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PrepareStats {
    /// Surfaces skipped because their shader is sky.
    pub skipped_sky: u64,
    /// Surfaces skipped because their shader is nodraw.
    pub skipped_nodraw: u64,
    /// Surfaces skipped because they have no light map.
    pub skipped_unlit: u64,
    /// Flares, fog volumes and bad surfaces skipped.
    pub skipped_other: u64,
    /// Convex faces kept, before splitting.
    pub faces: u64,
    /// Faces that needed splitting.
    pub faces_split: u64,
    /// Texel area of the faces' rectangles at mip 0, before splitting.
    pub texel_area_before: u64,
    /// Per face, its density (texels per world unit), in face order.
    pub densities: Vec<f32>,
    /// World-space polygon area before and after the preparation.
    pub area: AreaLoss,
}

/// One map after the preparation step, with no image decoded.
#[derive(Debug)]
pub struct PreparedMap {
    /// The map's name.
    pub name: String,
    /// The file as read.
    pub bsp: Bsp,
    /// Textures, by [`TextureId`].
    pub textures: Vec<TextureInfo>,
    /// Pieces.
    pub pieces: Vec<Piece>,
    /// Culling structure.
    pub visibility: Visibility,
    /// Spawn points.
    pub spawn_points: Vec<SpawnPoint>,
    /// Counts.
    pub stats: PrepareStats,
    /// Warnings.
    pub warnings: Warnings,
    /// The sky: its shader and polygons (`None`: no sky surface).
    pub sky: Option<PreparedSky>,
    lights: Vec<PieceLight>,
}

/// The sky of a prepared map (no image decoded).
#[derive(Clone, Debug)]
pub struct PreparedSky {
    /// The shader of most sky surfaces (a map rarely has more than one; the
    /// others' polygons are drawn with this one).
    pub shader: String,
    /// What its script says.
    pub info: SkyInfo,
    /// Convex polygons of all sky surfaces.
    pub polygons: Vec<Vec<Vec3>>,
}

/// The light-map index of a vertex-lit surface (Quake 3's
/// `LIGHTMAP_BY_VERTEX`): its light is in the vertex colours. Two of the
/// OpenArena maps (oa_ctf2, cbctf1) are lit this way almost entirely; their
/// pieces get illumination maps interpolated from the vertex colours.
pub const LIGHTMAP_BY_VERTEX: i32 = -3;

/// How a piece is lit.
#[derive(Clone, Debug)]
enum PieceLight {
    Lightmap { index: u32, lookup: LightLookup },
    Vertex { lookup: LightLookup },
}

#[derive(Clone, Debug)]
struct CachedTexture {
    file: Option<String>,
    width: u32,
    height: u32,
}

/// The search path, shader scripts and texture cache shared by maps.
pub struct Assets {
    search: SearchPath,
    shaders: ShaderTable,
    sizes: Mutex<HashMap<String, CachedTexture>>,
    decoded: Mutex<HashMap<String, Arc<Texture>>>,
}

impl std::fmt::Debug for Assets {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Assets")
            .field("search", &self.search)
            .field("shaders", &self.shaders.len())
            .finish()
    }
}

impl Assets {
    /// Opens a base folder of pk3 files with the default read limits.
    pub fn open(base: impl AsRef<Path>) -> Result<Assets, WorldError> {
        Ok(Self::new(SearchPath::open(base)?))
    }

    /// Assets with no files at all (every texture is a placeholder).
    pub fn none() -> Assets {
        Self::new(SearchPath::empty(ReadLimits::default()))
    }

    /// Assets over a search path; reads every `scripts/*.shader`.
    pub fn new(search: SearchPath) -> Assets {
        let mut shaders = ShaderTable::new();
        let mut names = search.list("scripts/", ".shader");
        crate::shader::script_order(&mut names);
        for name in names {
            if let Ok(bytes) = search.read(&name) {
                shaders.add_named_script(&name, &String::from_utf8_lossy(&bytes));
            }
        }
        Assets {
            search,
            shaders,
            sizes: Mutex::new(HashMap::new()),
            decoded: Mutex::new(HashMap::new()),
        }
    }

    /// The search path.
    pub fn search_path(&self) -> &SearchPath {
        &self.search
    }

    /// The shader scripts.
    pub fn shaders(&self) -> &ShaderTable {
        &self.shaders
    }

    /// The names of the maps in the search path (`maps/NAME.bsp`), sorted.
    pub fn map_names(&self) -> Vec<String> {
        self.search
            .list("maps/", ".bsp")
            .into_iter()
            .filter_map(|p| {
                let n = p.strip_prefix("maps/")?.strip_suffix(".bsp")?;
                (!n.contains('/')).then(|| n.to_string())
            })
            .collect()
    }

    /// Reads a map: a path to a `.bsp` file on disk, or a name looked up as
    /// `maps/NAME.bsp` in the search path. Returns its name and contents.
    pub fn read_bsp(&self, map: &str) -> Result<(String, Bsp), WorldError> {
        let path = Path::new(map);
        let (name, bytes, shown) = if map.to_ascii_lowercase().ends_with(".bsp") && path.is_file() {
            let name = path
                .file_stem()
                .map_or(map.to_string(), |s| s.to_string_lossy().into_owned());
            (
                name,
                read_file_capped(path, self.search.limits().max_file_bytes)?,
                path.display().to_string(),
            )
        } else {
            let name = map.trim_end_matches(".bsp").to_string();
            let file = format!("maps/{name}.bsp");
            let bytes = self.search.read(&file)?;
            (name, bytes, file)
        };
        let bsp = Bsp::parse(&bytes).map_err(|error| WorldError::Bsp { map: shown, error })?;
        Ok((name, bsp))
    }

    fn texture_size(&self, image: &str, warnings: &mut Warnings) -> CachedTexture {
        let stem = match image.rfind('.') {
            Some(dot) if !image[dot..].contains('/') => &image[..dot],
            _ => image,
        };
        let key = stem.to_ascii_lowercase();
        if let Some(c) = self
            .sizes
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(&key)
        {
            return c.clone();
        }
        let mut found = CachedTexture {
            file: None,
            width: PLACEHOLDER_SIZE,
            height: PLACEHOLDER_SIZE,
        };
        for ext in ["tga", "jpg", "png"] {
            let file = format!("{stem}.{ext}");
            if !self.search.contains(&file) {
                continue;
            }
            match self
                .search
                .read(&file)
                .map_err(|e| e.to_string())
                .and_then(|b| image_size(&b, ext))
            {
                Ok((w, h)) => {
                    found = CachedTexture {
                        file: Some(file),
                        width: w,
                        height: h,
                    };
                    break;
                }
                Err(e) => warnings.add("bad_texture", || format!("{file}: {e}")),
            }
        }
        self.sizes
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(key, found.clone());
        found
    }

    fn decode(&self, file: &str) -> Result<Arc<Texture>, String> {
        if let Some(t) = self
            .decoded
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(file)
        {
            return Ok(t.clone());
        }
        let bytes = self.search.read(file).map_err(|e| e.to_string())?;
        let ext = file.rsplit('.').next().unwrap_or("");
        let (w, h, rgb) = decode_rgb8(&bytes, ext)?;
        let t = Arc::new(Texture::from_rgb8(w, h, &rgb).map_err(|e| e.to_string())?);
        self.decoded
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(file.to_string(), t.clone());
        Ok(t)
    }

    /// The preparation step on one map (no image decoded, no light built).
    pub fn prepare(&self, map: &str, options: &LoadOptions) -> Result<PreparedMap, WorldError> {
        let (name, bsp) = self.read_bsp(map)?;
        self.prepare_bsp(name, bsp, options)
    }

    /// [`Assets::prepare`] for a map already read.
    pub fn prepare_bsp(
        &self,
        name: String,
        bsp: Bsp,
        options: &LoadOptions,
    ) -> Result<PreparedMap, WorldError> {
        options.check()?;
        let mut warnings = Warnings::default();
        let mut stats = PrepareStats::default();

        // Textures per shader, in shader order (ids are shader indexes of
        // the shaders that are used; assigned in first-use order).
        struct ShaderUse {
            info: ShaderInfo,
            skip: Option<&'static str>,
        }
        let uses: Vec<ShaderUse> = bsp
            .shaders
            .iter()
            .map(|s| {
                let info = self
                    .shaders
                    .get(&s.name)
                    .cloned()
                    .unwrap_or_else(ShaderInfo::unscripted);
                let skip = if info.sky.is_some() || s.surface_flags & SURF_SKY != 0 {
                    Some("sky")
                } else if info.nodraw || s.surface_flags & SURF_NODRAW != 0 {
                    Some("nodraw")
                } else if info.fog {
                    // A fog volume's face: the surface behind it is drawn.
                    Some("fog")
                } else if !options.vertex_lit
                    && (info.nolightmap || s.surface_flags & SURF_NOLIGHTMAP != 0)
                {
                    Some("unlit")
                } else {
                    None
                };
                ShaderUse { info, skip }
            })
            .collect();

        let mut texture_of_shader: Vec<Option<u32>> = vec![None; bsp.shaders.len()];
        let mut textures: Vec<TextureInfo> = Vec::new();
        let mut kept: Vec<usize> = Vec::new();
        let mut sky_surfaces: Vec<usize> = Vec::new();
        let vertex_lit = options.vertex_lit || bsp.lightmaps.is_empty();
        for (si, s) in bsp.surfaces.iter().enumerate() {
            let u = &uses[s.shader as usize];
            match s.surface_type {
                SurfaceType::Flare | SurfaceType::Bad => {
                    stats.skipped_other += 1;
                    continue;
                }
                _ => {}
            }
            match u.skip {
                Some("sky") => {
                    stats.skipped_sky += 1;
                    sky_surfaces.push(si);
                }
                Some("nodraw") => stats.skipped_nodraw += 1,
                Some("fog") => stats.skipped_other += 1,
                Some(_) => stats.skipped_unlit += 1,
                None if s.lightmap < 0
                    && !(vertex_lit
                        && (options.vertex_lit || s.lightmap == LIGHTMAP_BY_VERTEX)) =>
                {
                    stats.skipped_unlit += 1
                }
                None => {
                    let sh = s.shader as usize;
                    if texture_of_shader[sh].is_none() {
                        let shader_name = &bsp.shaders[sh].name;
                        let image = u.info.image.clone().unwrap_or_else(|| shader_name.clone());
                        let c = self.texture_size(&image, &mut warnings);
                        if c.file.is_none() {
                            warnings.add("missing_texture", || {
                                format!("{shader_name}: no image {image} (.tga/.jpg/.png); a checker stands in")
                            });
                        }
                        texture_of_shader[sh] = Some(textures.len() as u32);
                        let base = if u.info.script.is_empty() {
                            u.info.base.to_string()
                        } else {
                            format!("{} (in {})", u.info.base, u.info.script)
                        };
                        textures.push(TextureInfo {
                            name: shader_name.clone(),
                            file: c.file,
                            base,
                            tc_scale: u.info.tc_scale,
                            width: c.width,
                            height: c.height,
                        });
                    }
                    kept.push(si);
                }
            }
        }

        // Surfaces → pieces, in parallel, in surface order.
        let max_density = f64::from(options.max_density);
        let per_surface: Vec<(usize, SurfaceOut)> = kept
            .par_iter()
            .map(|&si| {
                let s = &bsp.surfaces[si];
                let tex = texture_of_shader[s.shader as usize].expect("texture assigned above");
                let t = &textures[tex as usize];
                let scale = uses[s.shader as usize].info.tc_scale;
                let size = DVec2::new(
                    f64::from(t.width) * f64::from(scale[0]),
                    f64::from(t.height) * f64::from(scale[1]),
                );
                (
                    si,
                    surface_pieces(
                        &bsp,
                        si,
                        tex,
                        size,
                        uses[s.shader as usize].info.two_sided,
                        options.density,
                        max_density,
                    ),
                )
            })
            .collect();

        let mut pieces = Vec::new();
        let mut lights = Vec::new();
        let mut surface_pieces_range: Vec<Range<u32>> = vec![0..0; bsp.surfaces.len()];
        for (si, out) in per_surface {
            let start = pieces.len() as u32;
            stats.faces += out.faces;
            stats.faces_split += out.faces_split;
            stats.texel_area_before += out.texel_area_before;
            stats.densities.extend(out.densities);
            stats.area.merge(&out.area);
            warnings.merge(out.warnings);
            pieces.extend(out.pieces);
            lights.extend(out.lights);
            surface_pieces_range[si] = start..pieces.len() as u32;
        }

        let sky = prepare_sky(&bsp, &sky_surfaces, |sh| {
            uses[sh].info.sky.clone().unwrap_or(SkyInfo {
                cloud_height: 128.0,
                ..SkyInfo::default()
            })
        });
        let visibility = build_visibility(&bsp, &surface_pieces_range);
        let spawn_points = spawn_points(&parse_entities(&bsp.entities));
        Ok(PreparedMap {
            name,
            bsp,
            textures,
            pieces,
            visibility,
            spawn_points,
            stats,
            warnings,
            lights,
            sky,
        })
    }

    /// Loads a map as a scene: textures decoded (a checker for each missing
    /// one) and, if asked, illumination maps built.
    pub fn load_scene(
        &self,
        map: &str,
        options: &LoadOptions,
    ) -> Result<(Scene, Warnings), WorldError> {
        let prepared = self.prepare(map, options)?;
        Ok(self.finish(prepared, options))
    }

    /// Turns a prepared map into a scene.
    pub fn finish(&self, prepared: PreparedMap, options: &LoadOptions) -> (Scene, Warnings) {
        let PreparedMap {
            name,
            bsp,
            textures,
            pieces,
            visibility,
            spawn_points,
            mut warnings,
            lights,
            sky,
            ..
        } = prepared;
        let sky = sky.map(|sky| self.sky_of(sky, &mut warnings));
        let decoded: Vec<(SceneTexture, Option<String>)> = textures
            .par_iter()
            .map(|t| {
                let (texture, found, err) = match &t.file {
                    Some(f) => match self.decode(f) {
                        Ok(tex) => ((*tex).clone(), true, None),
                        Err(e) => (
                            checker(&t.name, t.width, t.height),
                            false,
                            Some(format!("{f}: {e}")),
                        ),
                    },
                    None => (checker(&t.name, t.width, t.height), false, None),
                };
                (
                    SceneTexture {
                        name: t.name.clone(),
                        texture,
                        found,
                    },
                    err,
                )
            })
            .collect();
        let mut scene_textures = Vec::with_capacity(decoded.len());
        for (t, err) in decoded {
            if let Some(e) = err {
                warnings.add("bad_texture", || e);
            }
            scene_textures.push(t);
        }
        let illumination = if options.illumination {
            pieces
                .par_iter()
                .zip(lights.par_iter())
                .map(|(p, l)| match l {
                    PieceLight::Lightmap { index, lookup } => {
                        illumination::from_lightmap(p.rect, lookup, &bsp.lightmaps[*index as usize])
                    }
                    PieceLight::Vertex { lookup } => {
                        illumination::from_vertex_colors(p.rect, lookup)
                    }
                })
                .collect()
        } else {
            Vec::new()
        };
        let (mins, maxs) = bounds(&pieces);
        (
            Scene {
                name,
                textures: scene_textures,
                pieces,
                illumination,
                visibility,
                spawn_points,
                sky,
                solid: Solid::from_bsp(&bsp),
                mins,
                maxs,
            },
            warnings,
        )
    }
}

impl Assets {
    /// Decodes a sky's images (a missing one is a warning: a far box needs
    /// all six, else the clouds alone are drawn, else a plain colour).
    fn sky_of(&self, sky: PreparedSky, warnings: &mut Warnings) -> Sky {
        let mut load = |image: &str| -> Option<Texture> {
            let c = self.texture_size(image, warnings);
            let Some(file) = c.file else {
                warnings.add("missing_sky", || {
                    format!("{}: no sky image {image}", sky.shader)
                });
                return None;
            };
            match self.decode(&file) {
                Ok(t) => Some((*t).clone()),
                Err(e) => {
                    warnings.add("bad_texture", || format!("{file}: {e}"));
                    None
                }
            }
        };
        let far_box = sky.info.far_box.as_ref().and_then(|base| {
            let faces: Vec<Texture> = ["rt", "bk", "lf", "ft", "up", "dn"]
                .iter()
                .map_while(|side| load(&format!("{base}_{side}")))
                .collect();
            let faces: [Texture; 6] = faces.try_into().ok()?;
            Some(Box::new(faces))
        });
        let clouds = sky.info.clouds.as_ref().and_then(|c| {
            Some(SkyClouds {
                texture: load(&c.image)?,
                scale: c.scale,
                scroll: c.scroll,
            })
        });
        Sky {
            shader: sky.shader,
            polygons: sky.polygons,
            far_box,
            clouds,
            cloud_height: sky.info.cloud_height,
        }
    }
}

/// The convex polygons of the sky surfaces, and the sky shader most of them
/// use.
fn prepare_sky(
    bsp: &Bsp,
    surfaces: &[usize],
    info: impl Fn(usize) -> SkyInfo,
) -> Option<PreparedSky> {
    let mut count: HashMap<usize, usize> = HashMap::new();
    for &si in surfaces {
        *count.entry(bsp.surfaces[si].shader as usize).or_insert(0) += 1;
    }
    let (&shader, _) = count
        .iter()
        .max_by_key(|&(&sh, &n)| (n, std::cmp::Reverse(sh)))?;
    let mut polygons = Vec::new();
    for &si in surfaces {
        let s = &bsp.surfaces[si];
        let (verts, front, tris) = surface_triangles(bsp, s, DVec2::ONE);
        let mut area = AreaLoss::default();
        let (faces, ..) = prepare::build_faces(&verts, &front, &tris, &mut area);
        polygons.extend(faces.iter().map(|f| prepare::positions(&f.verts)));
    }
    Some(PreparedSky {
        shader: bsp.shaders[shader].name.clone(),
        info: info(shader),
        polygons,
    })
}

pub(crate) fn bounds(pieces: &[Piece]) -> (Vec3, Vec3) {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for p in pieces {
        for &v in &p.polygon {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if pieces.is_empty() {
        (Vec3::ZERO, Vec3::ZERO)
    } else {
        (lo, hi)
    }
}

/// A checker of the texture's own colour (from a hash of its name): a
/// missing texture stays recognisable and distinct from its neighbours.
pub fn checker(name: &str, width: u32, height: u32) -> Texture {
    let h = name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    });
    let c = [
        (h >> 8) as u8 | 0x80,
        (h >> 24) as u8 | 0x80,
        (h >> 40) as u8 | 0x80,
    ];
    let dark = c.map(|x| x / 3);
    Texture::from_fn(width, height, |x, y| {
        if ((x / 16) + (y / 16)) % 2 == 0 {
            c
        } else {
            dark
        }
    })
    .expect("placeholder size within the texture limits")
}

fn image_format(ext: &str) -> Result<image::ImageFormat, String> {
    image::ImageFormat::from_extension(ext).ok_or_else(|| format!("unknown image type .{ext}"))
}

fn image_limits() -> image::Limits {
    let mut l = image::Limits::default();
    l.max_image_width = Some(surfcache_texels::MAX_TEXTURE_SIZE);
    l.max_image_height = Some(surfcache_texels::MAX_TEXTURE_SIZE);
    l.max_alloc = Some(256 << 20);
    l
}

/// Width and height of an image file, reading only its header.
fn image_size(bytes: &[u8], ext: &str) -> Result<(u32, u32), String> {
    let mut r = image::ImageReader::with_format(Cursor::new(bytes), image_format(ext)?);
    r.limits(image_limits());
    let (w, h) = r.into_dimensions().map_err(|e| e.to_string())?;
    surfcache_texels::texture::check_texture_size(w, h).map_err(|e| e.to_string())?;
    Ok((w, h))
}

/// Decodes an image file to 8-bit RGB.
fn decode_rgb8(bytes: &[u8], ext: &str) -> Result<(u32, u32, Vec<u8>), String> {
    let mut r = image::ImageReader::with_format(Cursor::new(bytes), image_format(ext)?);
    r.limits(image_limits());
    let img = r.decode().map_err(|e| e.to_string())?.into_rgb8();
    Ok((img.width(), img.height(), img.into_raw()))
}

struct SurfaceOut {
    pieces: Vec<Piece>,
    lights: Vec<PieceLight>,
    faces: u64,
    faces_split: u64,
    texel_area_before: u64,
    densities: Vec<f32>,
    area: AreaLoss,
    warnings: Warnings,
}

/// A surface's triangles: vertices (texel coordinates = texture
/// coordinates × `texture_size`), per-vertex front directions, indexes.
/// Patches are tessellated.
fn surface_triangles(
    bsp: &Bsp,
    s: &crate::bsp::BspSurface,
    texture_size: DVec2,
) -> (Vec<PVert>, Vec<DVec3>, Vec<[u32; 3]>) {
    let lm_scale = LIGHTMAP_SIZE as f64;
    let to_pvert = |position: Vec3, st: glam::Vec2, lm: glam::Vec2, rgb: Vec3| PVert {
        pos: position.as_dvec3(),
        uv: st.as_dvec2() * texture_size,
        lm: lm.as_dvec2() * lm_scale,
        rgb: rgb.as_dvec3(),
    };
    match s.surface_type {
        SurfaceType::Patch => {
            let control: Vec<PatchVertex> = bsp
                .surface_vertices(s)
                .iter()
                .map(PatchVertex::from)
                .collect();
            let t = tessellate(&control, s.patch_width as usize, s.patch_height as usize);
            (
                t.vertices
                    .iter()
                    .map(|v| to_pvert(v.position, v.st, v.lightmap, v.color))
                    .collect(),
                t.vertices.iter().map(|v| v.normal.as_dvec3()).collect(),
                t.triangles,
            )
        }
        _ => {
            let vs = bsp.surface_vertices(s);
            let idx = bsp.surface_indexes(s);
            (
                vs.iter()
                    .map(|v| {
                        to_pvert(
                            v.position,
                            v.st,
                            v.lightmap,
                            Vec3::new(
                                f32::from(v.color[0]),
                                f32::from(v.color[1]),
                                f32::from(v.color[2]),
                            ),
                        )
                    })
                    .collect(),
                vs.iter().map(|v| v.normal.as_dvec3()).collect(),
                idx.chunks_exact(3)
                    .map(|c| [c[0] as u32, c[1] as u32, c[2] as u32])
                    .collect(),
            )
        }
    }
}

/// One surface → its pieces.
fn surface_pieces(
    bsp: &Bsp,
    si: usize,
    texture: u32,
    texture_size: DVec2,
    two_sided: bool,
    density: DensityMode,
    max_density: f64,
) -> SurfaceOut {
    let s = &bsp.surfaces[si];
    let lm_scale = LIGHTMAP_SIZE as f64;
    let (verts, front, tris) = surface_triangles(bsp, s, texture_size);
    let mut out = SurfaceOut {
        pieces: Vec::new(),
        lights: Vec::new(),
        faces: 0,
        faces_split: 0,
        texel_area_before: 0,
        densities: Vec::new(),
        area: AreaLoss::default(),
        warnings: Warnings::default(),
    };
    let shader = &bsp.shaders[s.shader as usize].name;
    let (faces, slivers, bad, remapped) =
        prepare::build_faces(&verts, &front, &tris, &mut out.area);
    if remapped > 0 {
        out.warnings.add("bad_texcoords", || {
            format!(
                "surface {si} ({shader}): {remapped} vertices with texture or light-map coordinates out of range; projected on their plane at 1 texel per unit"
            )
        });
    }
    for _ in 0..slivers {
        out.warnings.add("sliver_alone", || {
            format!(
                "surface {si} ({shader}): a sliver triangle fits no neighbour; kept with its own mapping"
            )
        });
    }
    for _ in 0..bad {
        out.warnings.add("bad_geometry", || {
            format!("surface {si} ({shader}): a triangle out of range dropped")
        });
    }
    for mut face in faces {
        if !prepare::control_density(&mut face, density, max_density, &mut out.warnings, || {
            format!("surface {si} ({shader})")
        }) {
            out.area.dropped_faces += prepare::polygon_area(&face.verts);
            continue;
        }
        let (u0, v0, u1, v1) = prepare::rect_of(&face.verts);
        out.faces += 1;
        out.texel_area_before += ((u1 - u0) * (v1 - v0)) as u64;
        let d = face.map.gu.cross(face.map.gv).length().sqrt() as f32;
        out.densities.push(d);
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for v in &face.verts {
            lo = lo.min(v.lm);
            hi = hi.max(v.lm);
        }
        let (lo, hi) = (
            lo.floor().max(DVec2::ZERO),
            hi.ceil().min(DVec2::splat(lm_scale)),
        );
        // One light ratio for the whole face, so that its pieces' samples
        // lie on one grid (vertex-lit light is linear: the coarsest).
        let ratio = if s.lightmap >= 0 {
            illumination::face_ratio(&LightLookup::new(&face.verts, lo, hi))
        } else {
            illumination::MAX_FACE_RATIO
        };
        let split = prepare::split_face(&face);
        if split.len() > 1 {
            out.faces_split += 1;
        }
        let plane = prepare::plane_of(&face);
        let texel_map = face.map.to_texel_map();
        for g in split {
            let verts = prepare::drop_repeated(g.verts);
            let lookup = LightLookup::new(&verts, lo, hi).with_ratio(ratio);
            out.lights.push(if s.lightmap >= 0 {
                PieceLight::Lightmap {
                    index: s.lightmap as u32,
                    lookup,
                }
            } else {
                PieceLight::Vertex { lookup }
            });
            let polygon = prepare::positions(&verts);
            out.area.output += prepare::area_of(&polygon);
            out.pieces.push(Piece {
                texture: TextureId(texture),
                polygon,
                texel_map,
                rect: g.rect,
                density: d,
                plane,
                two_sided,
                surface: si as u32,
            });
        }
    }
    out
}

fn build_visibility(bsp: &Bsp, surface_pieces: &[Range<u32>]) -> Visibility {
    let plane = |i: i32| {
        let p = &bsp.planes[i as usize];
        Plane {
            normal: p.normal,
            dist: p.dist,
        }
    };
    let child = |c: i32| {
        if c >= 0 {
            Child::Node(c as u32)
        } else {
            Child::Leaf((-(c as i64 + 1)) as u32)
        }
    };
    let nodes = bsp
        .nodes
        .iter()
        .map(|n| VisNode {
            plane: plane(n.plane),
            children: [child(n.children[0]), child(n.children[1])],
        })
        .collect();
    let mut in_leaf = vec![false; bsp.surfaces.len()];
    let mut leaf_pieces = Vec::new();
    let mut leafs = Vec::with_capacity(bsp.leafs.len());
    for l in &bsp.leafs {
        let first = leaf_pieces.len() as u32;
        let refs = &bsp.leaf_surfaces
            [l.first_leaf_surface as usize..(l.first_leaf_surface + l.num_leaf_surfaces) as usize];
        for &s in refs {
            in_leaf[s as usize] = true;
            leaf_pieces.extend(surface_pieces[s as usize].clone());
        }
        leafs.push(VisLeaf {
            cluster: l.cluster,
            mins: Vec3::from(l.mins.map(|x| x as f32)),
            maxs: Vec3::from(l.maxs.map(|x| x as f32)),
            first_piece: first,
            num_pieces: leaf_pieces.len() as u32 - first,
        });
    }
    let free_pieces = surface_pieces
        .iter()
        .enumerate()
        .filter(|(s, _)| !in_leaf[*s])
        .flat_map(|(_, r)| r.clone())
        .collect();
    Visibility {
        nodes,
        leafs,
        leaf_pieces,
        free_pieces,
        pvs: bsp.visibility.clone(),
    }
}
