//! Shader scripts (`scripts/*.shader`): what a surface cache needs of a
//! surface's shader — its base image, its density, its sky.
//!
//! A script is a list of `name { … }` blocks; inside, global keywords and
//! stages `{ … }`. We read:
//!
//! - `surfaceparm sky`, `surfaceparm nodraw`, `surfaceparm fog`: the
//!   surface carries no cached surface (a sky is drawn apart, see
//!   [`SkyInfo`]); `surfaceparm nolightmap`: it is lit by its vertex
//!   colours;
//! - `skyParms FARBOX CLOUDHEIGHT -`: a sky with the six far-box images
//!   `FARBOX_rt`, `_bk`, `_lf`, `_ft`, `_up`, `_dn` (`-` for none), clouds
//!   at that height;
//! - `cull none` / `cull disable` / `cull twosided`: seen from both sides;
//! - the stages, to find the **base stage** as Quake 3 draws it:
//!
//! # The base stage
//!
//! The base image is the first stage that textures the surface itself. A
//! stage does not when its map is `$lightmap` or `$whiteimage`, when its
//! texture coordinates are `tcGen environment` (a reflection, not the
//! surface), or when it is a `detail` stage (an optional fine overlay,
//! usually at `tcMod scale 8 8` or so). Where the `$lightmap` stage comes
//! first, the base is the stage that multiplies it by the texture: the
//! first texturing stage blended `blendFunc filter` (that is
//! `GL_DST_COLOR GL_ZERO`, or `GL_ZERO GL_SRC_COLOR`); if no stage is
//! blended that way, the first texturing stage. The base stage's
//! `tcMod scale` multiplies its texture coordinates (so a scale of 2 draws
//! the texture twice as dense). An `animMap FREQ img1 img2 …` stage's
//! first frame is the base image, and its frames and frequency are kept
//! ([`ShaderInfo::animation`]); the base stage's `tcMod scroll` is kept too
//! ([`ShaderInfo::scroll`]), for a renderer that animates its surfaces,
//! and so is the list of all its `tcMod`s in stage order
//! ([`ShaderInfo::tc_mods`]: `scale`, `scroll`, `rotate`, `stretch`,
//! `turb`, [`TcMod`]) and its `rgbGen wave` ([`ShaderInfo::rgb_wave`],
//! [`Wave`]). A `tcMod` or `rgbGen wave` whose arguments are not numbers
//! (or whose function is `noise` or unknown) is passed over.
//! [`BaseStage`] says which rule chose the image, for `inspect`.
//!
//! # Shaders defined more than once
//!
//! The engine lists `scripts/*.shader` in path order (case-insensitive,
//! the winning copy of each file in the pk3 search path), joins their text
//! in *reverse* order and takes the first definition of a name in the
//! joined text. So the definition in the script that sorts **last** wins,
//! and inside one script the first. [`ShaderTable::add_script`] is called
//! in path order and follows that rule: a later script's definition
//! replaces an earlier script's, a second definition in the same script is
//! ignored.
//!
//! A stage whose image lies under `maps/` and whose texture coordinates
//! are `tcGen lightmap` is a light map q3map2 wrote beside the map (its
//! light-style stages, or `-external` light maps referenced from generated
//! shaders), not the surface's texture: it is passed over like `$lightmap`.
//!
//! Everything else (`tcMod transform`, deforms, other colour and alpha
//! generators) is beyond what this surface cache of diffuse × light draws
//! and is ignored. Keywords that
//! Quake 3's renderer does not read at all — the compiler's `q3map_*`, the
//! editor's `qer_*`, other engines' extensions (`dp*`, `material`, …),
//! `surfaceparm` values Quake 3 does not define — are skipped to the end
//! of their line and listed in [`ShaderInfo::skipped`], which `inspect`
//! counts, never an error. When a shader name has no script, the name
//! itself is the image, as in the game.

use std::collections::HashMap;
use std::fmt;

/// A sky: far-box images and cloud layers.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SkyInfo {
    /// The far box's base name (`env/space1`): images
    /// `{base}_rt`, `_bk`, `_lf`, `_ft`, `_up`, `_dn`. `None` for `-`.
    pub far_box: Option<String>,
    /// `skyParms`' cloud height (Quake 3's default 128 where absent or `-`).
    pub cloud_height: f32,
    /// The first cloud stage: image, `tcMod scale` and `tcMod scroll` (texture
    /// repeats per second).
    pub clouds: Option<CloudLayer>,
}

/// A cloud stage of a sky shader.
#[derive(Clone, Debug, PartialEq)]
pub struct CloudLayer {
    /// The image as written.
    pub image: String,
    /// `tcMod scale` (1, 1 when absent).
    pub scale: [f32; 2],
    /// `tcMod scroll` in repeats per second (0, 0 when absent).
    pub scroll: [f32; 2],
}

/// Which rule chose a shader's base image (see the module doc).
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub enum BaseStage {
    /// No script defines the shader: its name is the image.
    #[default]
    NoScript,
    /// The script has no stage that textures the surface.
    NoStage,
    /// The first stage that textures the surface (1-based stage number).
    First {
        /// Stage number, from 1.
        stage: u32,
        /// Stages passed over before it, with why.
        skipped: Vec<(u32, &'static str)>,
        /// The image is the first frame of an `animMap`.
        anim_map: bool,
    },
    /// The `$lightmap` stage comes first; this is the stage blended with it
    /// as `filter`.
    Filter {
        /// Stage number, from 1.
        stage: u32,
        /// Stages passed over before it, with why.
        skipped: Vec<(u32, &'static str)>,
        /// The image is the first frame of an `animMap`.
        anim_map: bool,
    },
}

impl fmt::Display for BaseStage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let rest = |f: &mut fmt::Formatter<'_>, skipped: &[(u32, &str)], anim: bool| {
            if anim {
                write!(f, ", animMap's first frame")?;
            }
            for (n, why) in skipped {
                write!(f, "; stage {n} skipped ({why})")?;
            }
            Ok(())
        };
        match self {
            BaseStage::NoScript => write!(f, "no script defines the shader: its name is the image"),
            BaseStage::NoStage => write!(
                f,
                "no stage textures the surface: the shader name is the image"
            ),
            BaseStage::First {
                stage,
                skipped,
                anim_map,
            } => {
                write!(f, "stage {stage}: the first that textures the surface")?;
                rest(f, skipped, *anim_map)
            }
            BaseStage::Filter {
                stage,
                skipped,
                anim_map,
            } => {
                write!(
                    f,
                    "stage {stage}: blended as filter after the $lightmap stage"
                )?;
                rest(f, skipped, *anim_map)
            }
        }
    }
}

/// What the crate needs of one shader.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ShaderInfo {
    /// The base image path as written (its extension is not trusted), or
    /// `None` when no stage names one.
    pub image: Option<String>,
    /// How the base image was chosen.
    pub base: BaseStage,
    /// `tcMod scale` of the base stage (1, 1 when absent): the texture's
    /// repeats per texture-coordinate unit.
    pub tc_scale: [f32; 2],
    /// `surfaceparm sky` or `skyParms`: the sky, drawn apart.
    pub sky: Option<SkyInfo>,
    /// `surfaceparm nodraw`.
    pub nodraw: bool,
    /// `surfaceparm nolightmap`.
    pub nolightmap: bool,
    /// `surfaceparm fog`: a fog volume's face (not drawn as a surface).
    pub fog: bool,
    /// `cull none`, `disable` or `twosided`.
    pub two_sided: bool,
    /// The script that holds the definition used (empty for
    /// [`ShaderTable::add_script`] without a name).
    pub script: String,
    /// Keywords parsed and skipped (see the module doc), lower case, in
    /// script order; an unknown `surfaceparm` value as `surfaceparm VALUE`.
    pub skipped: Vec<String>,
    /// The light map this shader draws in place of `$lightmap`: the image
    /// of its first stage with `tcGen lightmap` and an image under `maps/`,
    /// in a shader with no `$lightmap` stage (q3map2's shaders for external
    /// light maps; [`crate::lightmaps`]).
    pub lightmap_image: Option<String>,
    /// The base stage's `animMap`: its frequency and every frame's image
    /// (the first is [`image`](Self::image)); `None` for a still image.
    pub animation: Option<AnimMap>,
    /// The base stage's `tcMod scroll`, summed, in texture repeats per
    /// second along `s` and `t` (0, 0 when absent).
    pub scroll: [f32; 2],
    /// Every well-formed `tcMod` of the base stage (`scale`, `scroll`,
    /// `rotate`, `stretch`, `turb`), in the order of the stage, which is
    /// the order Quake 3 applies them in ([`TcMod`]). A `tcMod` of another
    /// kind, or whose arguments are not numbers, is not listed.
    pub tc_mods: Vec<TcMod>,
    /// The base stage's `rgbGen wave` (`None`: another colour, or none).
    pub rgb_wave: Option<Wave>,
}

/// A periodic function of a shader's waves, over one period `[0, 1)`
/// (Quake 3's function tables, here evaluated exactly).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WaveFunc {
    /// `sin(2πx)`.
    Sin,
    /// 0 → 1 over the first quarter, down to −1 at three quarters, back to 0.
    Triangle,
    /// 1 over the first half, −1 over the second.
    Square,
    /// `x`: 0 rising to 1.
    Sawtooth,
    /// `1 − x`: 1 falling to 0.
    InverseSawtooth,
}

impl WaveFunc {
    /// The function named `name` (any case); `noise` and others are not.
    pub fn named(name: &str) -> Option<WaveFunc> {
        Some(match name.to_ascii_lowercase().as_str() {
            "sin" => WaveFunc::Sin,
            "triangle" => WaveFunc::Triangle,
            "square" => WaveFunc::Square,
            "sawtooth" => WaveFunc::Sawtooth,
            "inversesawtooth" => WaveFunc::InverseSawtooth,
            _ => return None,
        })
    }

    /// The value at `x` periods (the function repeats every period).
    pub fn at(self, x: f64) -> f64 {
        let f = x - x.floor();
        match self {
            WaveFunc::Sin => (std::f64::consts::TAU * f).sin(),
            WaveFunc::Triangle if f < 0.25 => 4.0 * f,
            WaveFunc::Triangle if f < 0.75 => 2.0 - 4.0 * f,
            WaveFunc::Triangle => 4.0 * f - 4.0,
            WaveFunc::Square if f < 0.5 => 1.0,
            WaveFunc::Square => -1.0,
            WaveFunc::Sawtooth => f,
            WaveFunc::InverseSawtooth => 1.0 - f,
        }
    }
}

/// A wave, `FUNC BASE AMPLITUDE PHASE FREQUENCY`: at `t` seconds,
/// `base + amplitude · func(phase + t · frequency)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wave {
    /// The periodic function.
    pub func: WaveFunc,
    /// The value the wave swings about.
    pub base: f32,
    /// How far it swings.
    pub amplitude: f32,
    /// Where in its period it starts, in periods.
    pub phase: f32,
    /// Periods a second.
    pub frequency: f32,
}

impl Wave {
    /// `FUNC BASE AMPLITUDE PHASE FREQUENCY`, the numbers finite; `None`
    /// for anything else (extra words after them are ignored).
    pub fn parse(args: &[String]) -> Option<Wave> {
        let func = WaveFunc::named(args.first()?)?;
        let [base, amplitude, phase, frequency] = numbers::<4>(args.get(1..)?)?;
        Some(Wave {
            func,
            base,
            amplitude,
            phase,
            frequency,
        })
    }

    /// The wave's value at `seconds`.
    pub fn at(&self, seconds: f64) -> f64 {
        let x = f64::from(self.phase) + seconds * f64::from(self.frequency);
        f64::from(self.base) + f64::from(self.amplitude) * self.func.at(x)
    }

    /// The least and greatest values the wave takes.
    pub fn range(&self) -> (f64, f64) {
        let (b, a) = (f64::from(self.base), f64::from(self.amplitude));
        let (lo, hi) = match self.func {
            WaveFunc::Sawtooth | WaveFunc::InverseSawtooth => (b, b + a),
            _ => (b - a, b + a),
        };
        (lo.min(hi), lo.max(hi))
    }
}

/// The first `N` of `args` as finite numbers.
fn numbers<const N: usize>(args: &[String]) -> Option<[f32; N]> {
    let mut out = [0.0; N];
    for (o, a) in out.iter_mut().zip(args) {
        *o = a.parse::<f32>().ok().filter(|x| x.is_finite())?;
    }
    (args.len() >= N).then_some(out)
}

/// One `tcMod` of a stage: a change of its texture coordinates `(s, t)`,
/// where the texture spans `[0, 1)` in each (Quake 3's semantics; `c` is
/// the texture's centre `(0.5, 0.5)`, `t` below the time in seconds).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TcMod {
    /// `tcMod scale S T`: `(s·S, t·T)` (neither zero).
    Scale([f32; 2]),
    /// `tcMod scroll S T`: `(s + S·t, t + T·t)`, repeats a second.
    Scroll([f32; 2]),
    /// `tcMod rotate DEGREES_PER_SECOND`: turned about `c` by
    /// `−DEGREES_PER_SECOND · t` degrees (the sign Quake 3 gives it).
    Rotate(f32),
    /// `tcMod stretch FUNC BASE AMP PHASE FREQ`: scaled about `c` by
    /// `1 / wave(t)`.
    Stretch(Wave),
    /// `tcMod turb BASE AMP PHASE FREQ`: `s` moved by
    /// `AMP · sin(2π((x + z) / 1024 + PHASE + t · FREQ))` and `t` by the
    /// same of `y`, `(x, y, z)` the world position (BASE is unused, as in
    /// Quake 3). Kept as a [`Wave`] of [`WaveFunc::Sin`].
    Turb(Wave),
}

impl TcMod {
    /// A `tcMod` line's words after `tcMod`; `None` for another kind or
    /// arguments that are not finite numbers.
    pub fn parse(args: &[String]) -> Option<TcMod> {
        let rest = args.get(1..)?;
        Some(match args.first()?.to_ascii_lowercase().as_str() {
            "scale" => {
                let s = numbers::<2>(rest)?;
                (s[0] != 0.0 && s[1] != 0.0).then_some(TcMod::Scale(s))?
            }
            "scroll" => TcMod::Scroll(numbers::<2>(rest)?),
            "rotate" => TcMod::Rotate(numbers::<1>(rest)?[0]),
            "stretch" => TcMod::Stretch(Wave::parse(rest)?),
            "turb" => {
                let [base, amplitude, phase, frequency] = numbers::<4>(rest)?;
                TcMod::Turb(Wave {
                    func: WaveFunc::Sin,
                    base,
                    amplitude,
                    phase,
                    frequency,
                })
            }
            _ => return None,
        })
    }

    /// Whether it changes with time in a way a whole-texel shift cannot
    /// draw: a rotation, a stretch or turbulence.
    pub fn warps(&self) -> bool {
        matches!(self, TcMod::Rotate(_) | TcMod::Stretch(_) | TcMod::Turb(_))
    }
}

/// An `animMap` stage: `animMap FREQUENCY image1 image2 …`.
#[derive(Clone, Debug, PartialEq)]
pub struct AnimMap {
    /// Frames a second (finite, positive).
    pub frequency: f32,
    /// The frames' images as written, in order (Quake 3 reads at most 8).
    pub images: Vec<String>,
}

/// The most frames an `animMap` has in Quake 3 (`MAX_IMAGE_ANIMATIONS`);
/// images past it are ignored, as the engine does.
pub const MAX_ANIM_FRAMES: usize = 8;

/// The keywords of a shader's body that Quake 3's renderer reads (or skips
/// knowingly: `light`, a keyword of its time that does nothing).
const Q3_SHADER_KEYWORDS: [&str; 14] = [
    "surfaceparm",
    "skyparms",
    "cull",
    "deformvertexes",
    "tesssize",
    "clamptime",
    "portal",
    "sort",
    "nopicmip",
    "nomipmaps",
    "polygonoffset",
    "entitymergable",
    "fogparms",
    "light",
];

/// The keywords of a stage that Quake 3's renderer reads.
const Q3_STAGE_KEYWORDS: [&str; 14] = [
    "map",
    "clampmap",
    "animmap",
    "videomap",
    "alphafunc",
    "depthfunc",
    "detail",
    "blendfunc",
    "rgbgen",
    "alphagen",
    "texgen",
    "tcgen",
    "tcmod",
    "depthwrite",
];

/// The `surfaceparm` values Quake 3's tools and game define.
const Q3_SURFACEPARMS: [&str; 31] = [
    "water",
    "slime",
    "lava",
    "playerclip",
    "monsterclip",
    "nodrop",
    "nonsolid",
    "origin",
    "trans",
    "detail",
    "structural",
    "areaportal",
    "clusterportal",
    "donotenter",
    "fog",
    "sky",
    "lightfilter",
    "alphashadow",
    "hint",
    "slick",
    "noimpact",
    "nomarks",
    "ladder",
    "nodamage",
    "metalsteps",
    "flesh",
    "nosteps",
    "nodraw",
    "pointlight",
    "nolightmap",
    "nodlight",
];

/// Whether a body keyword (lower case) is one Quake 3 does not read.
fn skipped_keyword(k: &str, known: &[&str]) -> bool {
    !known.contains(&k)
}

impl ShaderInfo {
    /// The info of a shader no script defines: the name is the image.
    pub fn unscripted() -> ShaderInfo {
        ShaderInfo {
            tc_scale: [1.0, 1.0],
            ..ShaderInfo::default()
        }
    }
}

/// All shaders of a set of scripts, by lower-case name.
#[derive(Clone, Debug, Default)]
pub struct ShaderTable {
    shaders: HashMap<String, ShaderInfo>,
    scripts: u32,
    /// Names defined in more than one script.
    overridden: u64,
}

impl ShaderTable {
    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    /// Parses one script and adds its shaders (see the module doc for the
    /// order: call this in path order). A name defined by an earlier script
    /// is replaced; a name defined twice in this script keeps its first
    /// definition.
    pub fn add_script(&mut self, text: &str) {
        self.add_named_script("", text);
    }

    /// [`ShaderTable::add_script`], remembering the script's name.
    pub fn add_named_script(&mut self, script: &str, text: &str) {
        self.scripts += 1;
        let this = self.scripts;
        let mut seen_here: HashMap<String, u32> = HashMap::new();
        let mut t = Tokenizer::new(text);
        while let Some(name) = t.next() {
            if name == "{" || name == "}" {
                continue;
            }
            if t.peek().as_deref() != Some("{") {
                continue;
            }
            t.next();
            let mut info = parse_body(&mut t);
            info.script = script.to_string();
            let key = name.to_ascii_lowercase();
            if seen_here.insert(key.clone(), this).is_some() {
                continue;
            }
            if self.shaders.insert(key, info).is_some() {
                self.overridden += 1;
            }
        }
    }

    /// The shader called `name`, if a script defines it.
    pub fn get(&self, name: &str) -> Option<&ShaderInfo> {
        self.shaders.get(&name.to_ascii_lowercase())
    }

    /// Number of shaders defined.
    pub fn len(&self) -> usize {
        self.shaders.len()
    }

    /// Whether no shader is defined.
    pub fn is_empty(&self) -> bool {
        self.shaders.is_empty()
    }

    /// How many definitions replaced one of an earlier script.
    pub fn overridden(&self) -> u64 {
        self.overridden
    }
}

/// The order in which the engine reads scripts: by path, compared as
/// Quake 3's `FS_PathCmp` does (letters upper-cased, `\\` and `:` as `/`).
pub fn script_order(names: &mut [String]) {
    let key = |s: &str| -> Vec<u8> {
        s.bytes()
            .map(|c| match c {
                b'\\' | b':' => b'/',
                c => c.to_ascii_uppercase(),
            })
            .collect()
    };
    names.sort_by_cached_key(|n| key(n));
}

/// One stage as far as the base rules care.
#[derive(Clone, Debug, Default)]
struct Stage {
    /// `map`/`clampMap` image, or the first frame of `animMap`.
    image: Option<String>,
    anim_map: bool,
    /// `animMap`'s frequency and frames (the first is `image`).
    animation: Option<AnimMap>,
    lightmap: bool,
    white: bool,
    /// `tcGen lightmap` (with an image under `maps/`: a light map).
    tcgen_lightmap: bool,
    environment: bool,
    detail: bool,
    filter: bool,
    scale: [f32; 2],
    scroll: [f32; 2],
    /// Every well-formed `tcMod` of the stage, in order.
    tc_mods: Vec<TcMod>,
    /// `rgbGen wave`.
    rgb_wave: Option<Wave>,
    skipped: Vec<String>,
}

impl Stage {
    /// A light map q3map2 wrote beside the map, drawn as this stage.
    fn map_lightmap(&self) -> bool {
        self.tcgen_lightmap
            && self.image.as_deref().is_some_and(|i| {
                i.replace('\\', "/")
                    .trim_start_matches('/')
                    .to_ascii_lowercase()
                    .starts_with("maps/")
            })
    }
}

fn parse_body(t: &mut Tokenizer) -> ShaderInfo {
    let mut info = ShaderInfo::unscripted();
    let mut stages: Vec<Stage> = Vec::new();
    let mut sky_parms: Option<(Option<String>, f32)> = None;
    let mut sky_parm = false;
    while let Some(tok) = t.next() {
        match tok.to_ascii_lowercase().as_str() {
            "}" => break,
            "{" => {
                let mut stage = parse_stage(t);
                info.skipped.append(&mut stage.skipped);
                stages.push(stage);
            }
            "surfaceparm" => match t.rest_of_line().first().map(|s| s.to_ascii_lowercase()) {
                Some(p) if p == "sky" => sky_parm = true,
                Some(p) if p == "nodraw" => info.nodraw = true,
                Some(p) if p == "nolightmap" => info.nolightmap = true,
                Some(p) if p == "fog" => info.fog = true,
                Some(p) if !Q3_SURFACEPARMS.contains(&p.as_str()) => {
                    info.skipped.push(format!("surfaceparm {p}"))
                }
                _ => {}
            },
            "skyparms" => {
                let args = t.rest_of_line();
                let far = args
                    .first()
                    .filter(|a| a.as_str() != "-")
                    .map(|a| a.to_string());
                let height = args
                    .get(1)
                    .and_then(|a| a.parse::<f32>().ok())
                    .filter(|h| h.is_finite() && *h > 0.0)
                    .unwrap_or(128.0);
                sky_parms = Some((far, height));
            }
            "cull" => {
                if let Some(v) = t.rest_of_line().first() {
                    let v = v.to_ascii_lowercase();
                    info.two_sided = v == "none" || v == "disable" || v == "twosided";
                }
            }
            other => {
                if skipped_keyword(other, &Q3_SHADER_KEYWORDS) {
                    info.skipped.push(other.to_string());
                }
                t.rest_of_line();
            }
        }
    }
    if sky_parm || sky_parms.is_some() {
        let (far_box, cloud_height) = sky_parms.unwrap_or((None, 128.0));
        let clouds = stages.iter().find_map(|s| {
            (!s.lightmap && !s.white).then_some(())?;
            Some(CloudLayer {
                image: s.image.clone()?,
                scale: s.scale,
                scroll: s.scroll,
            })
        });
        info.sky = Some(SkyInfo {
            far_box,
            cloud_height,
            clouds,
        });
    }
    if !stages.iter().any(|s| s.lightmap) {
        info.lightmap_image = stages
            .iter()
            .find(|s| s.map_lightmap())
            .and_then(|s| s.image.clone());
    }
    choose_base(&stages, &mut info);
    info
}

/// The base-stage rules of the module doc.
fn choose_base(stages: &[Stage], info: &mut ShaderInfo) {
    let mut skipped = Vec::new();
    let mut first: Option<usize> = None;
    let mut filter: Option<usize> = None;
    let lightmap_first = stages
        .first()
        .is_some_and(|s| s.lightmap || s.map_lightmap());
    for (i, s) in stages.iter().enumerate() {
        let n = i as u32 + 1;
        let why = if s.lightmap {
            Some("$lightmap")
        } else if s.map_lightmap() {
            Some("tcGen lightmap: a light map beside the map")
        } else if s.white {
            Some("$whiteimage")
        } else if s.image.is_none() {
            Some("no image")
        } else if s.environment {
            Some("tcGen environment")
        } else if s.detail {
            Some("detail")
        } else {
            None
        };
        match why {
            Some(w) => skipped.push((n, w)),
            None => {
                first.get_or_insert(i);
                if s.filter {
                    filter = Some(i);
                    break;
                }
                if !lightmap_first {
                    break;
                }
            }
        }
    }
    let chosen = match (lightmap_first, filter, first) {
        (true, Some(f), _) => Some((f, true)),
        (_, _, Some(i)) => Some((i, false)),
        _ => None,
    };
    let Some((i, by_filter)) = chosen else {
        info.base = BaseStage::NoStage;
        return;
    };
    let s = &stages[i];
    let n = i as u32 + 1;
    skipped.retain(|(k, _)| *k < n);
    info.image = s.image.clone();
    info.tc_scale = s.scale;
    info.animation = s.animation.clone();
    info.scroll = s.scroll;
    info.tc_mods = s.tc_mods.clone();
    info.rgb_wave = s.rgb_wave;
    info.base = if by_filter {
        BaseStage::Filter {
            stage: n,
            skipped,
            anim_map: s.anim_map,
        }
    } else {
        BaseStage::First {
            stage: n,
            skipped,
            anim_map: s.anim_map,
        }
    };
}

/// Reads a stage up to its `}`.
fn parse_stage(t: &mut Tokenizer) -> Stage {
    let mut st = Stage {
        scale: [1.0, 1.0],
        ..Stage::default()
    };
    let mut depth = 0;
    let num = |a: Option<&String>| {
        a.and_then(|a| a.parse::<f32>().ok())
            .filter(|x| x.is_finite())
    };
    while let Some(tok) = t.next() {
        match tok.to_ascii_lowercase().as_str() {
            "{" => depth += 1,
            "}" => {
                if depth == 0 {
                    break;
                }
                depth -= 1;
            }
            "map" | "clampmap" => {
                let args = t.rest_of_line();
                if let Some(a) = args.first() {
                    let low = a.to_ascii_lowercase();
                    if low == "$lightmap" {
                        st.lightmap = true;
                    } else if low == "$whiteimage" || low == "*white" {
                        st.white = true;
                    } else if !low.starts_with('$') {
                        st.image = Some(a.clone());
                    }
                }
            }
            "animmap" => {
                let args = t.rest_of_line();
                if let Some(a) = args.get(1) {
                    st.image = Some(a.clone());
                    st.anim_map = true;
                    let images: Vec<String> =
                        args[1..].iter().take(MAX_ANIM_FRAMES).cloned().collect();
                    st.animation = num(args.first())
                        .filter(|f| *f > 0.0)
                        .filter(|_| images.len() > 1)
                        .map(|frequency| AnimMap { frequency, images });
                }
            }
            "tcgen" | "texgen" => {
                let args = t.rest_of_line();
                if let Some(a) = args.first() {
                    st.environment |= a.eq_ignore_ascii_case("environment");
                    st.tcgen_lightmap |= a.eq_ignore_ascii_case("lightmap");
                }
            }
            "detail" => {
                st.detail = true;
                t.rest_of_line();
            }
            "blendfunc" => {
                let args: Vec<String> = t
                    .rest_of_line()
                    .iter()
                    .map(|a| a.to_ascii_lowercase())
                    .collect();
                let a: Vec<&str> = args.iter().map(String::as_str).collect();
                st.filter = matches!(
                    a.as_slice(),
                    ["filter", ..]
                        | ["gl_dst_color", "gl_zero", ..]
                        | ["gl_zero", "gl_src_color", ..]
                );
            }
            "tcmod" => {
                let args = t.rest_of_line();
                let kind = args.first().map(|a| a.to_ascii_lowercase());
                let (a, b) = (num(args.get(1)), num(args.get(2)));
                match (kind.as_deref(), a, b) {
                    (Some("scale"), Some(s), Some(u)) if s != 0.0 && u != 0.0 => {
                        st.scale = [st.scale[0] * s, st.scale[1] * u];
                    }
                    (Some("scroll"), Some(s), Some(u)) => {
                        st.scroll = [st.scroll[0] + s, st.scroll[1] + u];
                    }
                    _ => {}
                }
                if let Some(m) = TcMod::parse(&args) {
                    st.tc_mods.push(m);
                }
            }
            "rgbgen" => {
                let args = t.rest_of_line();
                if args.first().is_some_and(|a| a.eq_ignore_ascii_case("wave")) {
                    st.rgb_wave = Wave::parse(&args[1..]);
                }
            }
            other => {
                if skipped_keyword(other, &Q3_STAGE_KEYWORDS) {
                    st.skipped.push(other.to_string());
                }
                t.rest_of_line();
            }
        }
    }
    st
}

/// Quake 3's script tokenizer: whitespace-separated words, `"quoted
/// strings"`, `//` and `/* */` comments; braces are words of their own.
struct Tokenizer<'a> {
    s: &'a [u8],
    pos: usize,
    peeked: Option<(String, bool)>,
}

impl<'a> Tokenizer<'a> {
    fn new(text: &'a str) -> Self {
        Tokenizer {
            s: text.as_bytes(),
            pos: 0,
            peeked: None,
        }
    }

    /// The next token and whether a line break came before it.
    fn raw_next(&mut self) -> Option<(String, bool)> {
        if let Some(p) = self.peeked.take() {
            return Some(p);
        }
        let s = self.s;
        let mut newline = false;
        loop {
            while self.pos < s.len() && s[self.pos].is_ascii_whitespace() {
                newline |= s[self.pos] == b'\n';
                self.pos += 1;
            }
            if self.pos + 1 < s.len() && s[self.pos] == b'/' && s[self.pos + 1] == b'/' {
                while self.pos < s.len() && s[self.pos] != b'\n' {
                    self.pos += 1;
                }
                continue;
            }
            if self.pos + 1 < s.len() && s[self.pos] == b'/' && s[self.pos + 1] == b'*' {
                self.pos += 2;
                while self.pos + 1 < s.len() && !(s[self.pos] == b'*' && s[self.pos + 1] == b'/') {
                    newline |= s[self.pos] == b'\n';
                    self.pos += 1;
                }
                self.pos = (self.pos + 2).min(s.len());
                continue;
            }
            break;
        }
        if self.pos >= s.len() {
            return None;
        }
        let start = self.pos;
        let tok = match s[start] {
            b'{' | b'}' => {
                self.pos += 1;
                &s[start..start + 1]
            }
            b'"' => {
                let end = s[start + 1..]
                    .iter()
                    .position(|&c| c == b'"' || c == b'\n')
                    .map_or(s.len(), |p| start + 1 + p);
                self.pos = (end + 1).min(s.len());
                &s[start + 1..end]
            }
            _ => {
                while self.pos < s.len()
                    && !s[self.pos].is_ascii_whitespace()
                    && s[self.pos] != b'{'
                    && s[self.pos] != b'}'
                {
                    self.pos += 1;
                }
                &s[start..self.pos]
            }
        };
        Some((String::from_utf8_lossy(tok).into_owned(), newline))
    }

    fn next(&mut self) -> Option<String> {
        self.raw_next().map(|(t, _)| t)
    }

    fn peek(&mut self) -> Option<String> {
        if self.peeked.is_none() {
            self.peeked = self.raw_next();
        }
        self.peeked.as_ref().map(|(t, _)| t.clone())
    }

    /// The remaining tokens of the current line (braces excluded).
    fn rest_of_line(&mut self) -> Vec<String> {
        let mut out = Vec::new();
        loop {
            match self.raw_next() {
                Some((t, false)) if t != "{" && t != "}" => out.push(t),
                Some(other) => {
                    self.peeked = Some(other);
                    break;
                }
                None => break,
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(script: &str) -> ShaderInfo {
        let mut t = ShaderTable::new();
        t.add_script(script);
        assert_eq!(t.len(), 1, "{script}");
        t.shaders.into_values().next().unwrap()
    }

    #[test]
    fn lightmap_first_then_the_filter_stage() {
        let s = one(
            "textures/base/floor\n{\n qer_editorimage textures/base/floor_ed.tga\n\
             { map $lightmap\n rgbGen identity }\n\
             { map textures/base/glow.tga\n blendFunc add }\n\
             { map textures/base/floor.tga\n blendFunc GL_DST_COLOR GL_ZERO }\n}",
        );
        assert_eq!(s.image.as_deref(), Some("textures/base/floor.tga"));
        assert!(
            matches!(s.base, BaseStage::Filter { stage: 3, .. }),
            "{}",
            s.base
        );
    }

    #[test]
    fn lightmap_first_without_filter_takes_the_first_texturing_stage() {
        let s = one(
            "a\n{\n { map $lightmap }\n { map textures/a.tga\n blendFunc GL_ONE GL_ONE }\n\
             { map textures/b.tga\n blendFunc GL_ONE GL_ONE } }",
        );
        assert_eq!(s.image.as_deref(), Some("textures/a.tga"));
        assert!(matches!(s.base, BaseStage::First { stage: 2, .. }));
    }

    #[test]
    fn environment_stage_is_not_the_base() {
        let s = one("textures/base_light/xlight5\n{\n\
             { map textures/effects/envmap2.tga\n rgbGen identity\n tcGen environment }\n\
             { map textures/base_light/xlight5.tga\n blendfunc gl_one gl_one_minus_src_alpha }\n\
             { map $lightmap\n blendfunc filter } }");
        assert_eq!(s.image.as_deref(), Some("textures/base_light/xlight5.tga"));
        match &s.base {
            BaseStage::First { stage, skipped, .. } => {
                assert_eq!(*stage, 2);
                assert_eq!(skipped, &[(1, "tcGen environment")]);
            }
            b => panic!("{b}"),
        }
        assert!(s.to_owned().base.to_string().contains("tcGen environment"));
    }

    #[test]
    fn detail_stage_is_not_the_base() {
        let s = one(
            "t\n{\n { map textures/detail/noise.tga\n detail\n tcMod scale 8 8\n blendFunc GL_DST_COLOR GL_SRC_COLOR }\n\
             { map textures/t.tga\n tcMod scale 0.5 0.5 }\n { map $lightmap\n blendfunc filter } }",
        );
        assert_eq!(s.image.as_deref(), Some("textures/t.tga"));
        assert_eq!(
            s.tc_scale,
            [0.5, 0.5],
            "the base stage's scale, not the detail's"
        );
    }

    #[test]
    fn tcmod_scale_multiplies_and_animmap_gives_its_first_frame() {
        let s = one(
            "f\n{\n cull none\n { animMap 5 textures/a.tga textures/b.tga\n tcMod scale 2 3\n tcMod scale 2 0.5 } }",
        );
        assert_eq!(s.image.as_deref(), Some("textures/a.tga"));
        assert_eq!(s.tc_scale, [4.0, 1.5]);
        assert!(s.two_sided);
        assert_eq!(
            s.animation,
            Some(AnimMap {
                frequency: 5.0,
                images: vec!["textures/a.tga".into(), "textures/b.tga".into()]
            })
        );
        assert_eq!(s.scroll, [0.0, 0.0]);
        assert!(matches!(
            s.base,
            BaseStage::First {
                stage: 1,
                anim_map: true,
                ..
            }
        ));
        // A frequency that is no number, zero or one frame: a still image.
        for bad in [
            "animMap x a.tga b.tga",
            "animMap 0 a.tga b.tga",
            "animMap 2 a.tga",
        ] {
            let s = one(&format!("g {{ {{ {bad} }} }}"));
            assert_eq!(
                (s.image.as_deref(), s.animation),
                (Some("a.tga"), None),
                "{bad}"
            );
        }
        let s = one("h { { map h.tga\n tcMod scroll 0.5 -1\n tcMod scroll 0.25 0 } }");
        assert_eq!(s.scroll, [0.75, -1.0]);
    }

    #[test]
    fn tcmods_are_kept_in_stage_order_with_rgbgen_wave() {
        let s = one(
            "j\n{\n { map $lightmap }\n { map textures/pad.tga\n blendFunc filter\n rgbGen wave triangle 0.5 0.25 0.1 2\n\
             tcMod scale 2 2\n tcMod rotate -45\n tcMod stretch sin 1 0.1 0 0.5\n tcMod turb 0 0.05 0.25 1\n tcMod scroll 0.5 0 } }",
        );
        let sin = |base, amplitude, phase, frequency| Wave {
            func: WaveFunc::Sin,
            base,
            amplitude,
            phase,
            frequency,
        };
        assert_eq!(
            s.tc_mods,
            [
                TcMod::Scale([2.0, 2.0]),
                TcMod::Rotate(-45.0),
                TcMod::Stretch(sin(1.0, 0.1, 0.0, 0.5)),
                TcMod::Turb(sin(0.0, 0.05, 0.25, 1.0)),
                TcMod::Scroll([0.5, 0.0]),
            ]
        );
        assert!(!s.tc_mods[0].warps() && s.tc_mods[1].warps() && !s.tc_mods[4].warps());
        assert_eq!((s.tc_scale, s.scroll), ([2.0, 2.0], [0.5, 0.0]));
        assert_eq!(
            s.rgb_wave,
            Some(Wave {
                func: WaveFunc::Triangle,
                ..sin(0.5, 0.25, 0.1, 2.0)
            })
        );
        // Another stage's mods and colour are not the base stage's.
        let s = one(
            "k { { map k.tga } { map glow.tga\n blendFunc add\n tcMod rotate 30\n rgbGen wave sin 0 1 0 1 } }",
        );
        assert_eq!((s.tc_mods.as_slice(), s.rgb_wave), (&[][..], None));
    }

    #[test]
    fn malformed_tcmods_and_waves_are_passed_over() {
        for bad in [
            "tcMod rotate",
            "tcMod rotate fast",
            "tcMod rotate nan",
            "tcMod rotate inf",
            "tcMod stretch sin 1 0.1 0",
            "tcMod stretch noise 1 0.1 0 1",
            "tcMod stretch wobble 1 0.1 0 1",
            "tcMod stretch 1 0.1 0 1",
            "tcMod stretch sin 1 x 0 1",
            "tcMod turb 0 0.1 0",
            "tcMod turb sin 0 0.1 0 1",
            "tcMod scale 0 1",
            "tcMod scroll 1",
            "tcMod transform 1 0 0 1 0 0",
            "tcMod",
            "rgbGen wave",
            "rgbGen wave sin 0 1 0",
            "rgbGen wave noise 0 1 0 1",
            "rgbGen wave sin 0 1 0 1e999",
            "rgbGen identity",
        ] {
            let s = one(&format!(
                "m {{ {{ map m.tga\n {bad}\n tcMod rotate 10 }} }}"
            ));
            assert_eq!(s.image.as_deref(), Some("m.tga"), "{bad}");
            assert_eq!(s.tc_mods, [TcMod::Rotate(10.0)], "{bad}");
            assert_eq!(s.rgb_wave, None, "{bad}");
        }
        // Extra words after a wave's numbers are ignored, as the engine does.
        let s = one("n { { map n.tga\n rgbGen wave square 0.5 0.5 0 1 extra } }");
        assert_eq!(s.rgb_wave.map(|w| w.func), Some(WaveFunc::Square));
    }

    #[test]
    fn waves_follow_quake_3s_tables() {
        let w = |func| Wave {
            func,
            base: 1.0,
            amplitude: 2.0,
            phase: 0.25,
            frequency: 0.5,
        };
        // At t = 0.5 s the phase is 0.5 periods; at 1 s, 0.75.
        let at = |f, t| w(f).at(t);
        assert!((at(WaveFunc::Sin, 0.0) - 3.0).abs() < 1e-12);
        assert!((at(WaveFunc::Sin, 0.5) - 1.0).abs() < 1e-12);
        assert_eq!(at(WaveFunc::Triangle, 0.0), 3.0);
        assert_eq!(at(WaveFunc::Triangle, 0.5), 1.0);
        assert_eq!(at(WaveFunc::Triangle, 1.0), -1.0);
        assert_eq!(at(WaveFunc::Square, 0.0), 3.0);
        assert_eq!(at(WaveFunc::Square, 0.5), -1.0);
        assert_eq!(at(WaveFunc::Sawtooth, 0.5), 2.0);
        assert_eq!(at(WaveFunc::InverseSawtooth, 0.5), 2.0);
        assert_eq!(at(WaveFunc::InverseSawtooth, 1.0), 1.5);
        assert_eq!(w(WaveFunc::Sin).range(), (-1.0, 3.0));
        assert_eq!(w(WaveFunc::Sawtooth).range(), (1.0, 3.0));
        // Negative times wrap into the period: -0.25 periods is 0.75.
        assert_eq!(at(WaveFunc::Sawtooth, -1.0), 2.5);
    }

    #[test]
    fn whiteimage_and_no_stage() {
        let s = one("w\n{\n { map $whiteimage } }");
        assert_eq!(s.image, None);
        assert_eq!(s.base, BaseStage::NoStage);
    }

    #[test]
    fn sky_far_box_and_clouds() {
        let s = one(
            "textures/skies/blue\n{\n surfaceparm sky\n surfaceparm noimpact\n skyparms env/blue 512 -\n\
             { map textures/skies/clouds.tga\n tcMod scale 3 2\n tcMod scroll 0.05 -0.01 } }",
        );
        let sky = s.sky.unwrap();
        assert_eq!(sky.far_box.as_deref(), Some("env/blue"));
        assert_eq!(sky.cloud_height, 512.0);
        let c = sky.clouds.unwrap();
        assert_eq!(c.image, "textures/skies/clouds.tga");
        assert_eq!(c.scale, [3.0, 2.0]);
        assert_eq!(c.scroll, [0.05, -0.01]);
        let only = one("s\n{ surfaceparm sky\n skyparms - - - }");
        let sky = only.sky.unwrap();
        assert_eq!(
            (sky.far_box, sky.cloud_height, sky.clouds),
            (None, 128.0, None)
        );
    }

    #[test]
    fn later_script_wins_first_definition_inside_a_script() {
        let mut t = ShaderTable::new();
        t.add_named_script(
            "scripts/a.shader",
            "x { { map a1.tga } }\nx { { map a2.tga } }",
        );
        assert_eq!(t.get("X").unwrap().image.as_deref(), Some("a1.tga"));
        t.add_named_script("scripts/b.shader", "x { { map b.tga } }");
        let x = t.get("x").unwrap();
        assert_eq!(x.image.as_deref(), Some("b.tga"));
        assert_eq!(x.script, "scripts/b.shader");
        assert_eq!(t.overridden(), 1);
        let mut names = vec![
            "scripts/ab.shader".to_string(),
            "scripts/a_b.shader".to_string(),
            "scripts/B.shader".to_string(),
        ];
        script_order(&mut names);
        // Upper-cased, '_' (0x5F) sorts after every letter.
        assert_eq!(
            names,
            [
                "scripts/ab.shader",
                "scripts/a_b.shader",
                "scripts/B.shader"
            ]
        );
    }

    #[test]
    fn keywords_quake_3_does_not_read_are_skipped_and_listed() {
        let s = one(
            "textures/x/y\n{\n qer_editorimage textures/x/y.tga\n q3map_lightmapSize 512 512\n surfaceparm nolightmap\n surfaceparm grasssteps\n dpOffsetMapping - 2\n nopicmip\n {\n  map textures/x/y.tga\n  stage diffuseMap\n  rgbGen identity\n }\n}\n",
        );
        assert_eq!(
            s.skipped,
            [
                "qer_editorimage",
                "q3map_lightmapsize",
                "surfaceparm grasssteps",
                "dpoffsetmapping",
                "stage"
            ]
        );
        assert!(s.nolightmap);
        assert_eq!(s.image.as_deref(), Some("textures/x/y.tga"));
        // A light-style stage of q3map2 (after $lightmap) is neither the
        // base nor the shader's light map.
        let s = one(
            "void3/5D65\n{\n {\n  map $lightmap\n }\n {\n  map maps/void3/lm_0000.tga\n  blendFunc GL_SRC_ALPHA GL_ONE\n  tcGen lightmap\n }\n {\n  map textures/a/b.tga\n  blendFunc filter\n }\n}\n",
        );
        assert_eq!(s.lightmap_image, None);
        assert_eq!(s.image.as_deref(), Some("textures/a/b.tga"));
    }

    #[test]
    fn garbage_does_not_panic() {
        let mut t = ShaderTable::new();
        t.add_script("{ { } } name { map \"unterminated");
        t.add_script("/* never closed");
        t.add_script("a { { tcMod scale x } ");
        t.add_script("b { skyparms\n { blendfunc } { tcmod scroll } }");
        t.add_script("c { { tcmod rotate } { tcmod stretch } { rgbgen wave sin } { tcmod turb");
    }
}
