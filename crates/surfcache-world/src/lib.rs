//! Scenes for the KAGE surface cache.
//!
//! This crate is the article's *preparation* step. It turns a Quake 3 map
//! (OpenArena's, from `.pk3` files) or a built-in procedural scene into
//! what a surface cache consumes: convex polygons, each with a texture, an
//! affine map into that texture's texel space, a texel rectangle of at most
//! 256 × 256 at mip 0 and an illumination map at a quarter of its
//! resolution or coarser (no finer than its light map); plus the BSP tree, clusters and PVS to cull them, and camera
//! paths to fly through them.
//!
//! The pipeline, one module a stage:
//!
//! ```text
//! files (pk3 search path) ─► bsp (IBSP v46) ─► lightmaps (lump or beside the map)
//!   ─► shader (scripts) ─► patch (Bézier)
//!   ─► prepare (polygons in texel space, density, splitting) ─► illumination
//!   ─► scene (pieces, visibility) ◄─ builtin (procedural rooms, ray-cast light)
//!   ─► camera (Catmull–Rom paths, timed poses)   inspect (the report of one map)
//! bsp ─► solid (brushes, leaf clusters) ─► tour (spawn point to spawn point
//!   over the floors, around walls, at eye height) ─► camera
//! ```
//!
//! ```no_run
//! use surfcache_world::{Assets, LoadOptions};
//! let assets = Assets::open("/usr/share/games/openarena/baseoa")?;
//! let (scene, warnings) = assets.load_scene("oa_dm1", &LoadOptions::default())?;
//! println!("{} pieces, {} texels at mip 0", scene.pieces.len(), scene.texel_area());
//! # Ok::<(), surfcache_world::WorldError>(())
//! ```

#![forbid(unsafe_code)]

pub mod bsp;
pub mod builtin;
pub mod camera;
pub mod entities;
pub mod error;
pub mod files;
pub mod fixtures;
pub mod illumination;
pub mod inspect;
pub mod lightmaps;
pub mod load;
pub mod patch;
pub mod prepare;
pub mod scene;
pub mod shader;
pub mod solid;
pub mod test_data;
pub mod tour;
pub mod warnings;

pub use glam;

pub use builtin::{BuiltinOptions, builtin_scene};
pub use camera::{CameraPath, CameraPose, PathOptions};
pub use error::{BspError, FileError, ImageError, WorldError};
pub use files::{ReadLimits, SearchPath};
pub use load::{Assets, LoadOptions, PrepareLimits, PreparedMap, default_base};
pub use prepare::{AreaLoss, DensityMode};
pub use scene::{
    Animation, Child, MAX_PIECE_SIZE, MAX_TC_MODS, Piece, Plane, Scene, SceneTexture, Sky,
    SkyClouds, TexelMap, TexelRect, TextureId, VisLeaf, VisNode, Visibility, warping_tc_mods,
};
pub use shader::{TcMod, Wave, WaveFunc};
pub use solid::Solid;
pub use tour::{Tour, TourError, TourOptions};
pub use warnings::{Warning, Warnings, explain_counts};
