//! Loading a map: search path → `.bsp` → textures → pieces → scene.
//!
//! [`Assets`] holds what several maps share: the search path, the parsed
//! shader scripts and a cache of texture sizes and decoded textures.
//! [`Assets::prepare`] runs the preparation step on one map without
//! decoding any image ([`PreparedMap`], what `inspect` reports);
//! [`Assets::load_scene`] goes on to decode the textures and build the
//! illumination maps.

use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use glam::{DVec2, Vec3};
use rayon::prelude::*;
use surfcache_texels::{Texture, decode};

use crate::bsp::{Bsp, LIGHTMAP_SIZE, SURF_NODRAW, SURF_NOLIGHTMAP, SURF_SKY, SurfaceType};
use crate::entities::{SpawnPoint, parse_entities, spawn_points};
use crate::error::{ImageError, WorldError};
use crate::files::{ReadLimits, SearchPath, read_file_capped};
use crate::illumination::PieceLight;
use crate::lightmaps::{LightmapPlace, LightmapSet, deluxe_key};
use crate::prepare::{self, AreaLoss, DensityMode, SurfaceLight};
use crate::scene::{Piece, Scene, SceneTexture, Sky, SkyClouds, TextureId, Visibility};
use crate::shader::{ShaderInfo, ShaderTable, SkyInfo};
use crate::solid::Solid;
use crate::warnings::{Warning, Warnings};

/// The default base folder: where Debian's OpenArena packages put their
/// pk3 files.
pub const DEFAULT_BASE: &str = "/usr/share/games/openarena/baseoa";

/// The environment variable that overrides [`DEFAULT_BASE`].
pub const BASE_ENV: &str = "SURFCACHE_BASE";

/// The size of the checker that stands in for a missing texture.
pub const PLACEHOLDER_SIZE: u32 = 128;

/// The texels at mip 0 a map's textures may have together, by the sizes
/// their headers declare (a damaged image's checker is as large as its
/// header says). Past it a texture is a [`PLACEHOLDER_SIZE`] checker, with
/// a `bad_texture` warning: a few bytes of header declaring the largest
/// size each must not add up to more memory than a process has. Far above
/// the largest maps' textures, room for four of the largest images.
pub const MAX_TEXTURE_TEXELS: u64 = 1 << 26;

/// The pieces a map may prepare into. Each face's texel rectangle is
/// bounded ([`crate::prepare::MAX_FACE_TEXELS`]), but not the number of
/// faces a file of a given size declares; far above what real maps make.
pub const MAX_PIECES: usize = 1 << 20;

/// The light samples a map's illumination maps may have together (when
/// they are built): far above what real maps need, a fraction of memory.
pub const MAX_LIGHT_SAMPLES: u64 = 1 << 28;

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
    /// What a map's file may make the preparation allocate.
    ///
    /// Default value: [`PrepareLimits::default`].
    pub limits: PrepareLimits,
}

/// Bounds on what the preparation allocates for one map, from sizes the
/// file declares: its textures' headers, the number of its faces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PrepareLimits {
    /// Texels at mip 0 of the map's textures together.
    ///
    /// Default value: [`MAX_TEXTURE_TEXELS`].
    pub texture_texels: u64,
    /// Pieces of the map.
    ///
    /// Default value: [`MAX_PIECES`].
    pub pieces: usize,
    /// Light samples of the map's illumination maps together.
    ///
    /// Default value: [`MAX_LIGHT_SAMPLES`].
    pub light_samples: u64,
}

impl Default for PrepareLimits {
    fn default() -> Self {
        PrepareLimits {
            texture_texels: MAX_TEXTURE_TEXELS,
            pieces: MAX_PIECES,
            light_samples: MAX_LIGHT_SAMPLES,
        }
    }
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            density: DensityMode::Native,
            max_density: 16.0,
            illumination: true,
            vertex_lit: true,
            limits: PrepareLimits::default(),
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
    /// The image files of an `animMap` base stage's frames after the first
    /// ([`crate::shader::AnimMap`]), each found and of the first frame's
    /// size; empty for a still texture. They are decoded with the scene
    /// ([`SceneTexture::animation`](crate::scene::SceneTexture::animation))
    /// and count in [`PrepareLimits::texture_texels`] after every base
    /// image, so that they never change a still texture.
    pub frames: Vec<String>,
    /// Frames of the `animMap` left out: missing, of another size than
    /// the first, or past the limit of texture texels.
    pub frames_left_out: u32,
    /// The `animMap`'s frames a second (0 for a still texture).
    pub frequency: f32,
    /// The base stage's `tcMod scroll`, texture repeats a second.
    pub scroll: [f32; 2],
    /// The base stage's `tcMod`s when they warp the texture
    /// ([`SceneTexture::tc_mods`](crate::scene::SceneTexture::tc_mods)).
    pub tc_mods: Vec<crate::shader::TcMod>,
    /// The base stage's `rgbGen wave`.
    pub rgb_wave: Option<crate::shader::Wave>,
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
    /// Per light-mapped face, texels at mip 0 per light-map texel (the
    /// ratio of light to texels: about 16 with OpenArena's 128² light maps,
    /// less with larger ones), in face order.
    pub texels_per_luxel: Vec<f32>,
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
    /// Other places for a tour's stops ([`crate::entities::waypoints`]).
    pub waypoints: Vec<SpawnPoint>,
    /// Counts.
    pub stats: PrepareStats,
    /// Warnings.
    pub warnings: Warnings,
    /// The sky: its shader and polygons (`None`: no sky surface).
    pub sky: Option<PreparedSky>,
    /// The light maps the drawn surfaces use, from the lump or from images
    /// beside the map ([`crate::lightmaps`]).
    pub lightmaps: LightmapSet,
    /// Shader keywords that were parsed and skipped (engine extensions,
    /// compiler and editor keywords, unknown `surfaceparm` values), over
    /// the shaders the drawn surfaces use: keyword → count.
    pub skipped_keywords: std::collections::BTreeMap<String, u64>,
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
        self.read_bsp_at(map).map(|(name, bsp, _)| (name, bsp))
    }

    /// [`Assets::read_bsp`], and for a file on disk the folder it lies in.
    fn read_bsp_at(&self, map: &str) -> Result<(String, Bsp, Option<PathBuf>), WorldError> {
        let path = Path::new(map);
        let is_file = map.to_ascii_lowercase().ends_with(".bsp") && path.is_file();
        let beside = is_file.then(|| {
            path.parent()
                .filter(|p| !p.as_os_str().is_empty())
                .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
        });
        let (name, bytes, shown) = if is_file {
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
        Ok((name, bsp, beside))
    }

    /// The file an image name finds (its extension not trusted: `.tga`,
    /// `.jpg`, `.png` are tried in turn, as for a shader's image), if any
    /// is found and readable.
    pub fn image_file(&self, image: &str) -> Option<String> {
        self.texture_size(image, &mut Warnings::default()).file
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
            match self.image_size(&file) {
                Ok((w, h)) => {
                    found = CachedTexture {
                        file: Some(file),
                        width: w,
                        height: h,
                    };
                    break;
                }
                Err(e) => warnings.add(Warning::BadTexture, || e.to_string()),
            }
        }
        self.sizes
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(key, found.clone());
        found
    }

    /// The size an image file declares (its header only).
    fn image_size(&self, file: &str) -> Result<(u32, u32), ImageError> {
        let format = image_format(file)?;
        let bytes = self.search.read(file)?;
        decode::image_size(&bytes, Some(format)).map_err(|error| ImageError::Decode {
            file: file.to_string(),
            error,
        })
    }

    fn decode(&self, file: &str) -> Result<Arc<Texture>, ImageError> {
        if let Some(t) = self
            .decoded
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(file)
        {
            return Ok(t.clone());
        }
        let format = image_format(file)?;
        let bytes = self.search.read(file)?;
        let t =
            Arc::new(
                Texture::decode_as(&bytes, format).map_err(|error| ImageError::Decode {
                    file: file.to_string(),
                    error,
                })?,
            );
        self.decoded
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(file.to_string(), t.clone());
        Ok(t)
    }

    /// The preparation step on one map (no image decoded, no light built).
    pub fn prepare(&self, map: &str, options: &LoadOptions) -> Result<PreparedMap, WorldError> {
        let (name, bsp, beside) = self.read_bsp_at(map)?;
        self.prepare_read(name, bsp, beside.as_deref(), options)
    }

    /// [`Assets::prepare`] for a map already read (its external light maps,
    /// if any, are looked up in the search path).
    pub fn prepare_bsp(
        &self,
        name: String,
        bsp: Bsp,
        options: &LoadOptions,
    ) -> Result<PreparedMap, WorldError> {
        self.prepare_read(name, bsp, None, options)
    }

    /// The preparation step, one named step after another: the shaders'
    /// uses, the light maps, the surfaces kept and their textures, the
    /// animation frames, the pieces, then the sky, visibility and entities.
    fn prepare_read(
        &self,
        name: String,
        bsp: Bsp,
        beside: Option<&Path>,
        options: &LoadOptions,
    ) -> Result<PreparedMap, WorldError> {
        options.check()?;
        let mut warnings = Warnings::default();
        let mut stats = PrepareStats::default();
        let uses = self.shader_uses(&bsp, options);
        let entities = parse_entities(&bsp.entities);
        let place = LightmapPlace {
            name: &name,
            search: &self.search,
            beside,
        };
        let lightmaps = surface_lightmaps(&bsp, &uses, &entities, place, &mut warnings);
        let mut chosen =
            self.choose_surfaces(&bsp, &uses, &lightmaps, options, &mut stats, &mut warnings);
        self.add_frames(&uses, &mut chosen, options.limits.texture_texels);
        let per_surface = surfaces_to_pieces(&name, &bsp, &uses, &chosen, &lightmaps, options)?;
        let (pieces, lights, surface_pieces_range) =
            gather_pieces(&bsp, &chosen, per_surface, &mut stats, &mut warnings);
        if options.illumination {
            check_light_samples(&name, &pieces, &lights, options.limits.light_samples)?;
        }

        let sky = prepare_sky(&bsp, &chosen.sky_surfaces, |sh| {
            uses[sh].info.sky.clone().unwrap_or(SkyInfo {
                cloud_height: 128.0,
                ..SkyInfo::default()
            })
        });
        let visibility = Visibility::from_bsp(&bsp, &surface_pieces_range);
        let spawn_points = spawn_points(&entities);
        let waypoints = crate::entities::waypoints(&entities);
        let skipped_keywords = skipped_keywords(&uses, &chosen.texture_of_shader);
        Ok(PreparedMap {
            name,
            bsp,
            textures: chosen.textures,
            pieces,
            visibility,
            spawn_points,
            waypoints,
            stats,
            warnings,
            lights,
            sky,
            lightmaps,
            skipped_keywords,
        })
    }

    /// Each shader of the map (in shader order) with what its script says
    /// and whether its surfaces are skipped.
    fn shader_uses(&self, bsp: &Bsp, options: &LoadOptions) -> Vec<ShaderUse> {
        bsp.shaders
            .iter()
            .map(|s| {
                let info = self
                    .shaders
                    .get(&s.name)
                    .cloned()
                    .unwrap_or_else(ShaderInfo::unscripted);
                let skip = if info.sky.is_some() || s.surface_flags & SURF_SKY != 0 {
                    Some(Skip::Sky)
                } else if info.nodraw || s.surface_flags & SURF_NODRAW != 0 {
                    Some(Skip::Nodraw)
                } else if info.fog {
                    Some(Skip::Fog)
                } else if !options.vertex_lit
                    && (info.nolightmap || s.surface_flags & SURF_NOLIGHTMAP != 0)
                {
                    Some(Skip::Unlit)
                } else {
                    None
                };
                ShaderUse { info, skip }
            })
            .collect()
    }

    /// Which surfaces are drawn (counting the others in `stats`), and the
    /// texture of each shader they use: ids in the order of first use.
    fn choose_surfaces(
        &self,
        bsp: &Bsp,
        uses: &[ShaderUse],
        lightmaps: &LightmapSet,
        options: &LoadOptions,
        stats: &mut PrepareStats,
        warnings: &mut Warnings,
    ) -> ChosenSurfaces {
        let mut chosen = ChosenSurfaces {
            texture_of_shader: vec![None; bsp.shaders.len()],
            textures: Vec::new(),
            kept: Vec::new(),
            sky_surfaces: Vec::new(),
            texture_texels: 0,
            animated: Vec::new(),
        };
        // A map with no light map at all (none in the lump, none found
        // beside it) keeps its vertex-lit surfaces whatever the options say.
        let vertex_lit = options.vertex_lit || (bsp.lightmaps.is_empty() && !lightmaps.any());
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
                Some(Skip::Sky) => {
                    stats.skipped_sky += 1;
                    chosen.sky_surfaces.push(si);
                }
                Some(Skip::Nodraw) => stats.skipped_nodraw += 1,
                Some(Skip::Fog) => stats.skipped_other += 1,
                Some(Skip::Unlit) => stats.skipped_unlit += 1,
                None if s.lightmap < 0
                    && u.info.lightmap_image.is_none()
                    && !(vertex_lit
                        && (options.vertex_lit || s.lightmap == LIGHTMAP_BY_VERTEX)) =>
                {
                    stats.skipped_unlit += 1
                }
                None => {
                    let sh = s.shader as usize;
                    if chosen.texture_of_shader[sh].is_none() {
                        let texture = self.texture_info(
                            &bsp.shaders[sh].name,
                            &u.info,
                            &mut chosen.texture_texels,
                            options.limits.texture_texels,
                            warnings,
                        );
                        chosen.texture_of_shader[sh] = Some(chosen.textures.len() as u32);
                        chosen.textures.push(texture);
                        chosen.animated.push((chosen.textures.len() - 1, sh));
                    }
                    chosen.kept.push(si);
                }
            }
        }
        chosen
    }

    /// The texture of shader `shader_name` (its base image's size, or a
    /// checker's when the image is missing or would pass `limit` texels of
    /// textures with the `texture_texels` counted so far, which it adds to).
    fn texture_info(
        &self,
        shader_name: &str,
        info: &ShaderInfo,
        texture_texels: &mut u64,
        limit: u64,
        warnings: &mut Warnings,
    ) -> TextureInfo {
        let image = info
            .image
            .clone()
            .unwrap_or_else(|| shader_name.to_string());
        let mut c = self.texture_size(&image, warnings);
        let texels = u64::from(c.width) * u64::from(c.height);
        if *texture_texels + texels > limit {
            warnings.add(Warning::BadTexture, || {
                format!(
                    "{shader_name}: {image} ({}x{}) passes the map's {limit} texels of textures; a checker stands in",
                    c.width, c.height
                )
            });
            c = CachedTexture {
                file: None,
                width: PLACEHOLDER_SIZE,
                height: PLACEHOLDER_SIZE,
            };
        }
        *texture_texels += u64::from(c.width) * u64::from(c.height);
        if c.file.is_none() {
            warnings.add(Warning::MissingTexture, || {
                format!("{shader_name}: no image {image} (.tga/.jpg/.png); a checker stands in")
            });
        }
        let base = if info.script.is_empty() {
            info.base.to_string()
        } else {
            format!("{} (in {})", info.base, info.script)
        };
        TextureInfo {
            name: shader_name.to_string(),
            file: c.file,
            base,
            tc_scale: info.tc_scale,
            width: c.width,
            height: c.height,
            frames: Vec::new(),
            frames_left_out: 0,
            frequency: 0.0,
            scroll: info.scroll,
            tc_mods: crate::scene::warping_tc_mods(&info.tc_mods),
            rgb_wave: info.rgb_wave,
        }
    }

    /// The frames of animated textures, after every base image: they take
    /// what `limit` leaves and never change a still texture.
    fn add_frames(&self, uses: &[ShaderUse], chosen: &mut ChosenSurfaces, limit: u64) {
        for &(t, sh) in &chosen.animated {
            let Some(anim) = &uses[sh].info.animation else {
                continue;
            };
            let t = &mut chosen.textures[t];
            if t.file.is_none() {
                continue;
            }
            for image in &anim.images[1..] {
                let c = self.texture_size(image, &mut Warnings::default());
                let texels = u64::from(c.width) * u64::from(c.height);
                match c.file {
                    Some(f)
                        if (c.width, c.height) == (t.width, t.height)
                            && chosen.texture_texels + texels <= limit =>
                    {
                        chosen.texture_texels += texels;
                        t.frames.push(f);
                    }
                    _ => t.frames_left_out += 1,
                }
            }
            if !t.frames.is_empty() {
                t.frequency = anim.frequency;
            }
        }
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
            waypoints,
            mut warnings,
            lights,
            sky,
            lightmaps,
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
                            Some(e.to_string()),
                        ),
                    },
                    None => (checker(&t.name, t.width, t.height), false, None),
                };
                (
                    SceneTexture {
                        scroll: t.scroll,
                        tc_mods: t.tc_mods.clone(),
                        rgb_wave: t.rgb_wave,
                        ..SceneTexture::still(t.name.clone(), texture, found)
                    },
                    err,
                )
            })
            .collect();
        let mut scene_textures = Vec::with_capacity(decoded.len());
        for (t, err) in decoded {
            if let Some(e) = err {
                warnings.add(Warning::BadTexture, || e);
            }
            scene_textures.push(t);
        }
        add_animation_frames(self, &textures, &mut scene_textures);
        let illumination = if options.illumination {
            pieces
                .par_iter()
                .zip(lights.par_iter())
                .map(|(p, l)| l.illumination(p.rect, &lightmaps))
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
                waypoints,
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
                warnings.add(Warning::MissingSky, || {
                    format!("{}: no sky image {image}", sky.shader)
                });
                return None;
            };
            match self.decode(&file) {
                Ok(t) => Some((*t).clone()),
                Err(e) => {
                    warnings.add(Warning::BadTexture, || e.to_string());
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

/// Why a shader's surfaces are left out of the pieces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Skip {
    /// A sky: drawn apart from the cache.
    Sky,
    /// `nodraw`.
    Nodraw,
    /// A fog volume's face: the surface behind it is drawn.
    Fog,
    /// No light map, and the options leave vertex-lit surfaces out.
    Unlit,
}

/// A shader of the map as the preparation uses it: what its script says,
/// and whether its surfaces are left out.
struct ShaderUse {
    info: ShaderInfo,
    skip: Option<Skip>,
}

/// The surfaces the preparation draws and the textures they use.
struct ChosenSurfaces {
    /// Per shader, its texture (`None`: no kept surface uses it).
    texture_of_shader: Vec<Option<u32>>,
    /// Textures, by [`TextureId`].
    textures: Vec<TextureInfo>,
    /// Surfaces kept, in surface order.
    kept: Vec<usize>,
    /// Sky surfaces, in surface order.
    sky_surfaces: Vec<usize>,
    /// Texels at mip 0 of the textures so far, animation frames included.
    texture_texels: u64,
    /// Each texture with its shader, for the animation frames after them.
    animated: Vec<(usize, usize)>,
}

/// The light maps of the surfaces that may be drawn, from the lump or from
/// images beside the map, and those that shaders draw in place of
/// `$lightmap`.
fn surface_lightmaps(
    bsp: &Bsp,
    uses: &[ShaderUse],
    entities: &[crate::entities::Entity],
    place: LightmapPlace<'_>,
    warnings: &mut Warnings,
) -> LightmapSet {
    let drawable = |s: &&crate::bsp::BspSurface| {
        matches!(
            s.surface_type,
            SurfaceType::Planar | SurfaceType::Patch | SurfaceType::TriangleSoup
        ) && uses[s.shader as usize].skip.is_none()
    };
    let used: std::collections::BTreeSet<u32> = bsp
        .surfaces
        .iter()
        .filter(drawable)
        .filter_map(|s| u32::try_from(s.lightmap).ok())
        .collect();
    let mut lightmaps =
        crate::lightmaps::resolve(bsp, &used, deluxe_key(entities), place, warnings);
    let named: std::collections::BTreeSet<String> = bsp
        .surfaces
        .iter()
        .filter(|s| s.lightmap < 0 && drawable(s))
        .filter_map(|s| uses[s.shader as usize].info.lightmap_image.clone())
        .collect();
    crate::lightmaps::resolve_named(&mut lightmaps, &named, place, warnings);
    lightmaps
}

/// How kept surface `s` is lit: by its light map (from the lump, or the
/// image its shader names), flat when that is missing, else by its vertex
/// colours.
fn surface_light(
    s: &crate::bsp::BspSurface,
    info: &ShaderInfo,
    lightmaps: &LightmapSet,
) -> SurfaceLight {
    let key = match (s.lightmap, info.lightmap_image.as_deref()) {
        (i, _) if i >= 0 => Some(Some(i as u32)),
        (_, Some(image)) => Some(lightmaps.named_key(image)),
        _ => None,
    };
    match key {
        None => SurfaceLight::Vertex,
        Some(key) => match key.and_then(|k| lightmaps.get_key(k).map(|m| (k, m))) {
            Some((key, m)) => SurfaceLight::Lightmap {
                key,
                size: DVec2::new(m.width() as f64, m.height() as f64),
            },
            None => SurfaceLight::Missing,
        },
    }
}

/// The kept surfaces → pieces, in parallel, in surface order. Once past the
/// limit of pieces the surfaces left are not prepared and the map is
/// refused.
fn surfaces_to_pieces(
    name: &str,
    bsp: &Bsp,
    uses: &[ShaderUse],
    chosen: &ChosenSurfaces,
    lightmaps: &LightmapSet,
    options: &LoadOptions,
) -> Result<Vec<prepare::SurfaceOut>, WorldError> {
    let max_density = f64::from(options.max_density);
    // Pieces made so far.
    let made = std::sync::atomic::AtomicUsize::new(0);
    let per_surface: Vec<Option<prepare::SurfaceOut>> = chosen
        .kept
        .par_iter()
        .map(|&si| {
            use std::sync::atomic::Ordering::Relaxed;
            if made.load(Relaxed) > options.limits.pieces {
                return None;
            }
            let s = &bsp.surfaces[si];
            let info = &uses[s.shader as usize].info;
            let tex = chosen.texture_of_shader[s.shader as usize].expect("texture assigned");
            let t = &chosen.textures[tex as usize];
            let look = prepare::SurfaceLook {
                texture: tex,
                texture_size: DVec2::new(
                    f64::from(t.width) * f64::from(info.tc_scale[0]),
                    f64::from(t.height) * f64::from(info.tc_scale[1]),
                ),
                light: surface_light(s, info, lightmaps),
                two_sided: info.two_sided,
            };
            let out = prepare::surface_pieces(bsp, si, look, options.density, max_density);
            made.fetch_add(out.pieces.len(), Relaxed);
            Some(out)
        })
        .collect();
    let made = made.into_inner();
    if made > options.limits.pieces {
        return Err(WorldError::TooLarge {
            map: name.to_string(),
            what: "pieces",
            count: made as u64,
            limit: options.limits.pieces as u64,
        });
    }
    Ok(per_surface
        .into_iter()
        .map(|out| out.expect("every surface prepared within the limit"))
        .collect())
}

/// The pieces and their lights of every kept surface (`per_surface`, in
/// surface order) joined, their counts and warnings added to `stats` and
/// `warnings`; with each surface's range of pieces.
fn gather_pieces(
    bsp: &Bsp,
    chosen: &ChosenSurfaces,
    per_surface: Vec<prepare::SurfaceOut>,
    stats: &mut PrepareStats,
    warnings: &mut Warnings,
) -> (Vec<Piece>, Vec<PieceLight>, Vec<Range<u32>>) {
    let mut pieces = Vec::new();
    let mut lights = Vec::new();
    let mut surface_pieces_range: Vec<Range<u32>> = vec![0..0; bsp.surfaces.len()];
    for (&si, out) in chosen.kept.iter().zip(per_surface) {
        let start = pieces.len() as u32;
        stats.faces += out.faces;
        stats.faces_split += out.faces_split;
        stats.texel_area_before += out.texel_area_before;
        stats.densities.extend(out.densities);
        stats.texels_per_luxel.extend(out.texels_per_luxel);
        stats.area.merge(&out.area);
        warnings.merge(out.warnings);
        pieces.extend(out.pieces);
        lights.extend(out.lights);
        surface_pieces_range[si] = start..pieces.len() as u32;
    }
    (pieces, lights, surface_pieces_range)
}

/// Refuses a map whose illumination maps would pass `limit` light samples.
fn check_light_samples(
    name: &str,
    pieces: &[Piece],
    lights: &[PieceLight],
    limit: u64,
) -> Result<(), WorldError> {
    let samples: u64 = pieces
        .iter()
        .zip(lights)
        .map(|(p, l)| l.samples(p.rect))
        .sum();
    if samples > limit {
        return Err(WorldError::TooLarge {
            map: name.to_string(),
            what: "light samples",
            count: samples,
            limit,
        });
    }
    Ok(())
}

/// The shader keywords skipped, over the shaders of drawn surfaces:
/// keyword → count.
fn skipped_keywords(
    uses: &[ShaderUse],
    texture_of_shader: &[Option<u32>],
) -> std::collections::BTreeMap<String, u64> {
    let mut skipped = std::collections::BTreeMap::new();
    for (sh, u) in uses.iter().enumerate() {
        if texture_of_shader[sh].is_some() {
            for k in &u.info.skipped {
                *skipped.entry(k.clone()).or_insert(0) += 1;
            }
        }
    }
    skipped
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
        let (verts, front, tris) =
            prepare::surface_triangles(bsp, s, DVec2::ONE, DVec2::splat(LIGHTMAP_SIZE as f64));
        let mut area = AreaLoss::default();
        let faces = prepare::build_faces(&verts, &front, &tris, &mut area).faces;
        polygons.extend(faces.iter().map(|f| prepare::positions(&f.verts)));
    }
    Some(PreparedSky {
        shader: bsp.shaders[shader].name.clone(),
        info: info(shader),
        polygons,
    })
}

/// Decodes the other frames of every animated texture and appends them to
/// `scene` (the scene's textures, one per entry of `textures` so far),
/// setting the animated ones' [`SceneTexture::animation`]. A frame that
/// does not decode, or decodes to another size than its first frame, is
/// left out; an animation left with one frame is a still texture.
fn add_animation_frames(assets: &Assets, textures: &[TextureInfo], scene: &mut Vec<SceneTexture>) {
    let decoded: Vec<(usize, Vec<Texture>)> = textures
        .par_iter()
        .enumerate()
        .filter(|(i, t)| !t.frames.is_empty() && scene[*i].found)
        .map(|(i, t)| {
            let size = (scene[i].texture.width(), scene[i].texture.height());
            let frames = t
                .frames
                .iter()
                .filter_map(|f| assets.decode(f).ok())
                .filter(|f| (f.width(), f.height()) == size)
                .map(|f| (*f).clone())
                .collect();
            (i, frames)
        })
        .collect();
    for (i, frames) in decoded {
        if frames.is_empty() {
            continue;
        }
        let mut ids = vec![TextureId(i as u32)];
        for (k, texture) in frames.into_iter().enumerate() {
            ids.push(TextureId(scene.len() as u32));
            let name = format!("{} (frame {})", scene[i].name, k + 2);
            let (scroll, tc_mods, rgb_wave) =
                (scene[i].scroll, scene[i].tc_mods.clone(), scene[i].rgb_wave);
            scene.push(SceneTexture {
                scroll,
                tc_mods,
                rgb_wave,
                ..SceneTexture::still(name, texture, true)
            });
        }
        scene[i].animation = Some(crate::scene::Animation {
            frequency: textures[i].frequency,
            frames: ids,
        });
    }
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

/// The decoder's format for a file name's extension.
fn image_format(file: &str) -> Result<decode::ImageFormat, ImageError> {
    file.rsplit_once('.')
        .and_then(|(_, ext)| decode::ImageFormat::from_extension(ext))
        .ok_or_else(|| ImageError::UnknownType {
            file: file.to_string(),
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::FileError;

    /// An uncompressed true-colour TGA, top-left origin.
    fn tga(w: u16, h: u16) -> Vec<u8> {
        let mut out = vec![0u8, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0];
        out.extend_from_slice(&w.to_le_bytes());
        out.extend_from_slice(&h.to_le_bytes());
        out.extend_from_slice(&[24, 0x20]);
        out.extend(std::iter::repeat_n([0u8, 0, 255], usize::from(w * h)).flatten());
        out
    }

    #[test]
    fn textures_are_sized_and_decoded_by_the_texels_decoder_with_typed_errors() {
        let dir = std::env::temp_dir().join(format!("surfcache-load-{}", std::process::id()));
        let textures = dir.join("textures");
        std::fs::create_dir_all(&textures).unwrap();
        std::fs::write(textures.join("good.tga"), tga(2, 1)).unwrap();
        std::fs::write(textures.join("short.tga"), &tga(2, 1)[..10]).unwrap();
        std::fs::write(textures.join("huge.tga"), &tga(5000, 1)[..18]).unwrap();
        let assets = Assets::open(&dir).unwrap();
        let mut warnings = Warnings::default();

        let good = assets.texture_size("textures/good", &mut warnings);
        assert_eq!(
            (good.file.as_deref(), good.width, good.height),
            (Some("textures/good.tga"), 2, 1)
        );
        let t = assets.decode("textures/good.tga").unwrap();
        assert_eq!(
            t.level(0).unwrap().texels()[0],
            surfcache_texels::Rgb565(0xF800)
        );
        assert_eq!(warnings.total(), 0);

        // A damaged file and one over the size limit: placeholders, warned.
        for name in ["textures/short", "textures/huge"] {
            let c = assets.texture_size(name, &mut warnings);
            assert_eq!((c.file, c.width), (None, PLACEHOLDER_SIZE), "{name}");
        }
        assert_eq!(warnings.count(Warning::BadTexture), 2);
        let e = assets.decode("textures/short.tga").unwrap_err();
        assert!(matches!(e, ImageError::Decode { .. }), "{e:?}");
        assert!(e.to_string().starts_with("textures/short.tga: "), "{e}");
        let e = assets.decode("textures/missing.tga").unwrap_err();
        assert!(
            matches!(e, ImageError::File(FileError::NotFound { .. })),
            "{e:?}"
        );
        let e = assets.decode("textures/good.bmp").unwrap_err();
        assert!(matches!(e, ImageError::UnknownType { .. }), "{e:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
