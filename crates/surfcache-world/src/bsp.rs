//! The Quake 3 map file: IBSP version 46, read and written.
//!
//! A `.bsp` starts with the magic `IBSP`, the version (46) and a directory
//! of 17 lumps, each an (offset, length) pair of little-endian `i32`s. Every
//! lump but the entity text and the visibility data is an array of
//! fixed-size records:
//!
//! | # | lump | record bytes | what |
//! |---|---|---|---|
//! | 0 | entities | text | spawn points, lights, worldspawn |
//! | 1 | shaders | 72 | name (64 bytes), surface flags, content flags |
//! | 2 | planes | 16 | normal, distance |
//! | 3 | nodes | 36 | plane, two children, integer bounds |
//! | 4 | leafs | 48 | cluster, area, bounds, leaf-surface and leaf-brush ranges |
//! | 5 | leaf surfaces | 4 | surface index |
//! | 6 | leaf brushes | 4 | brush index |
//! | 7 | models | 40 | bounds, surface and brush ranges |
//! | 8 | brushes | 12 | side range, shader |
//! | 9 | brush sides | 8 | plane, shader |
//! | 10 | vertices | 44 | position, texture st, light-map st, normal, colour |
//! | 11 | indexes | 4 | vertex index, relative to a surface's first vertex |
//! | 12 | fogs | 72 | shader name, brush, visible side |
//! | 13 | surfaces | 104 | shader, fog, type, vertex and index ranges, light map, patch size |
//! | 14 | light maps | 49152 | 128 × 128 × RGB8 (empty for `-external` maps) |
//! | 15 | light grid | 8 | ambient and directed RGB, direction |
//! | 16 | visibility | — | cluster count, bytes per cluster, PVS bits |
//!
//! [`Bsp::parse`] checks, before allocating anything, that each lump lies
//! inside the file and is a whole number of records; since every allocation
//! is then bounded by the file's length, a hostile file cannot ask for more
//! memory than a small multiple of its own size. After reading it checks
//! every cross reference (a surface's shader, a node's children, a leaf's
//! surface range, each index of a surface…) so that the rest of the crate can
//! index without checks; a surface's light-map index is the exception, as
//! light maps may live outside the file (`crate::lightmaps` resolves it).
//! [`Bsp::to_bytes`] writes the same layout back; the two round-trip
//! exactly.

use glam::{Vec2, Vec3};

use crate::error::BspError;

/// The 17 lumps of an IBSP v46 file, in directory order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
pub enum Lump {
    Entities,
    Shaders,
    Planes,
    Nodes,
    Leafs,
    LeafSurfaces,
    LeafBrushes,
    Models,
    Brushes,
    BrushSides,
    Vertices,
    Indexes,
    Fogs,
    Surfaces,
    Lightmaps,
    LightGrid,
    Visibility,
}

impl Lump {
    /// All lumps in directory order.
    pub const ALL: [Lump; 17] = [
        Lump::Entities,
        Lump::Shaders,
        Lump::Planes,
        Lump::Nodes,
        Lump::Leafs,
        Lump::LeafSurfaces,
        Lump::LeafBrushes,
        Lump::Models,
        Lump::Brushes,
        Lump::BrushSides,
        Lump::Vertices,
        Lump::Indexes,
        Lump::Fogs,
        Lump::Surfaces,
        Lump::Lightmaps,
        Lump::LightGrid,
        Lump::Visibility,
    ];

    /// The size of one record, or 1 for the byte lumps (entities, visibility).
    pub fn record_size(self) -> usize {
        match self {
            Lump::Entities | Lump::Visibility => 1,
            Lump::Shaders | Lump::Fogs => 72,
            Lump::Planes => 16,
            Lump::Nodes => 36,
            Lump::Leafs => 48,
            Lump::LeafSurfaces | Lump::LeafBrushes | Lump::Indexes => 4,
            Lump::Models => 40,
            Lump::Brushes => 12,
            Lump::BrushSides | Lump::LightGrid => 8,
            Lump::Vertices => 44,
            Lump::Surfaces => 104,
            Lump::Lightmaps => LIGHTMAP_BYTES,
        }
    }

    /// The lump's name as the error messages print it.
    pub fn name(self) -> &'static str {
        match self {
            Lump::Entities => "entities",
            Lump::Shaders => "shaders",
            Lump::Planes => "planes",
            Lump::Nodes => "nodes",
            Lump::Leafs => "leafs",
            Lump::LeafSurfaces => "leaf surfaces",
            Lump::LeafBrushes => "leaf brushes",
            Lump::Models => "models",
            Lump::Brushes => "brushes",
            Lump::BrushSides => "brush sides",
            Lump::Vertices => "vertices",
            Lump::Indexes => "indexes",
            Lump::Fogs => "fogs",
            Lump::Surfaces => "surfaces",
            Lump::Lightmaps => "light maps",
            Lump::LightGrid => "light grid",
            Lump::Visibility => "visibility",
        }
    }
}

impl std::fmt::Display for Lump {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The magic at the start of every file.
pub const MAGIC: [u8; 4] = *b"IBSP";
/// The only version read: Quake 3 Arena and OpenArena.
pub const VERSION: i32 = 46;
/// Width and height of a stored light map.
pub const LIGHTMAP_SIZE: usize = 128;
/// Bytes of one stored light map (RGB8).
pub const LIGHTMAP_BYTES: usize = LIGHTMAP_SIZE * LIGHTMAP_SIZE * 3;
const HEADER_BYTES: usize = 8 + 17 * 8;

/// Surface flag: the sky (drawn as a sky box, never cached).
pub const SURF_SKY: i32 = 0x4;
/// Surface flag: no draw surface at all.
pub const SURF_NODRAW: i32 = 0x80;
/// Surface flag: the surface has no light map.
pub const SURF_NOLIGHTMAP: i32 = 0x400;

/// A shader reference: its name and flags.
#[derive(Clone, Debug, PartialEq)]
pub struct BspShader {
    /// The shader's name, e.g. `textures/base_wall/concrete` (up to 63 bytes).
    pub name: String,
    /// `SURF_*` flags.
    pub surface_flags: i32,
    /// `CONTENTS_*` flags.
    pub content_flags: i32,
}

/// A plane: points `p` with `normal · p = dist`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BspPlane {
    /// Unit normal.
    pub normal: Vec3,
    /// Distance from the origin along the normal.
    pub dist: f32,
}

/// An inner node of the BSP tree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BspNode {
    /// Index of its splitting plane.
    pub plane: i32,
    /// Front and back child: `>= 0` a node, `< 0` the leaf `-(child + 1)`.
    pub children: [i32; 2],
    /// Integer bounds.
    pub mins: [i32; 3],
    /// Integer bounds.
    pub maxs: [i32; 3],
}

/// A leaf of the BSP tree: a convex cell of space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BspLeaf {
    /// Visibility cluster, or -1 for a leaf inside solid.
    pub cluster: i32,
    /// Area portal area.
    pub area: i32,
    /// Integer bounds.
    pub mins: [i32; 3],
    /// Integer bounds.
    pub maxs: [i32; 3],
    /// First entry in the leaf-surface lump.
    pub first_leaf_surface: i32,
    /// Number of leaf-surface entries.
    pub num_leaf_surfaces: i32,
    /// First entry in the leaf-brush lump.
    pub first_leaf_brush: i32,
    /// Number of leaf-brush entries.
    pub num_leaf_brushes: i32,
}

/// A model: model 0 is the world, the others are doors, platforms and such.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BspModel {
    /// Bounds.
    pub mins: Vec3,
    /// Bounds.
    pub maxs: Vec3,
    /// First surface.
    pub first_surface: i32,
    /// Number of surfaces.
    pub num_surfaces: i32,
    /// First brush.
    pub first_brush: i32,
    /// Number of brushes.
    pub num_brushes: i32,
}

/// A convex brush (for collision).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BspBrush {
    /// First brush side.
    pub first_side: i32,
    /// Number of sides.
    pub num_sides: i32,
    /// Shader.
    pub shader: i32,
}

/// One side of a brush.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BspBrushSide {
    /// Plane.
    pub plane: i32,
    /// Shader.
    pub shader: i32,
}

/// A vertex of a draw surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BspVertex {
    /// World position.
    pub position: Vec3,
    /// Texture coordinates in repeats of the texture (before `tcMod`).
    pub st: Vec2,
    /// Light-map coordinates, 0..1 across the surface's light map (128 ×
    /// 128 in the lump; an external one has its own size).
    pub lightmap: Vec2,
    /// Normal.
    pub normal: Vec3,
    /// Vertex colour (RGBA8).
    pub color: [u8; 4],
}

/// A fog volume.
#[derive(Clone, Debug, PartialEq)]
pub struct BspFog {
    /// Shader name.
    pub shader: String,
    /// Brush, or -1.
    pub brush: i32,
    /// Visible side, or -1.
    pub visible_side: i32,
}

/// The four kinds of draw surface (0 is an unused "bad" type).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SurfaceType {
    /// Type 0: never produced by the compiler; skipped.
    Bad,
    /// Type 1: a planar polygon, triangulated by its indexes.
    Planar,
    /// Type 2: a grid of biquadratic Bézier patches.
    Patch,
    /// Type 3: an arbitrary triangle mesh (models).
    TriangleSoup,
    /// Type 4: a flare (a light sprite; skipped).
    Flare,
}

impl SurfaceType {
    fn from_i32(v: i32) -> Option<SurfaceType> {
        Some(match v {
            0 => SurfaceType::Bad,
            1 => SurfaceType::Planar,
            2 => SurfaceType::Patch,
            3 => SurfaceType::TriangleSoup,
            4 => SurfaceType::Flare,
            _ => return None,
        })
    }

    fn to_i32(self) -> i32 {
        match self {
            SurfaceType::Bad => 0,
            SurfaceType::Planar => 1,
            SurfaceType::Patch => 2,
            SurfaceType::TriangleSoup => 3,
            SurfaceType::Flare => 4,
        }
    }
}

/// A draw surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BspSurface {
    /// Shader.
    pub shader: i32,
    /// Fog, or -1 (not checked: some maps store 0 without any fog).
    pub fog: i32,
    /// Kind of surface.
    pub surface_type: SurfaceType,
    /// First vertex.
    pub first_vertex: i32,
    /// Number of vertices.
    pub num_vertices: i32,
    /// First index.
    pub first_index: i32,
    /// Number of indexes (a multiple of 3).
    pub num_indexes: i32,
    /// Light map, or negative for none (-1), vertex lighting (-3) and such.
    pub lightmap: i32,
    /// Light-map rectangle as stored (most maps leave it zero).
    pub lightmap_origin_xy: [i32; 2],
    /// Light-map rectangle size as stored (most maps leave it zero).
    pub lightmap_size: [i32; 2],
    /// World position of the light map's corner.
    pub lightmap_origin: Vec3,
    /// Light-map s and t world vectors, and the surface normal (planar).
    pub lightmap_vecs: [Vec3; 3],
    /// Patch control points across (patches only).
    pub patch_width: i32,
    /// Patch control points down (patches only).
    pub patch_height: i32,
}

/// An RGB8 light map: 128 × 128 in the file's lump, any size when it is an
/// external image (`maps/NAME/lm_0000.tga`, see [`crate::lightmaps`]).
#[derive(Clone, PartialEq)]
pub struct Lightmap {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl std::fmt::Debug for Lightmap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Lightmap({}x{})", self.width, self.height)
    }
}

impl Lightmap {
    /// A light map of the lump's size from its `LIGHTMAP_BYTES` bytes (rows
    /// top to bottom, RGB per texel); `None` for any other length.
    pub fn from_lump(rgb: Vec<u8>) -> Option<Lightmap> {
        Self::new(LIGHTMAP_SIZE, LIGHTMAP_SIZE, rgb)
    }

    /// A `width × height` light map from its RGB8 rows, top to bottom;
    /// `None` when a side is zero or `rgb` is not `width × height × 3`
    /// bytes.
    pub fn new(width: usize, height: usize, rgb: Vec<u8>) -> Option<Lightmap> {
        let ok = width > 0
            && height > 0
            && width.checked_mul(height).and_then(|n| n.checked_mul(3)) == Some(rgb.len());
        ok.then_some(Lightmap { width, height, rgb })
    }

    /// Texels across.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Texels down.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The RGB8 rows, top to bottom.
    pub fn rgb(&self) -> &[u8] {
        &self.rgb
    }

    /// The RGB8 texel at (x, y), `x < width`, `y < height`.
    pub fn texel(&self, x: usize, y: usize) -> [u8; 3] {
        let i = (y * self.width + x) * 3;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
}

/// The potentially visible set: which clusters may see which.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BspVisibility {
    /// Number of clusters.
    pub num_clusters: usize,
    /// Bytes per cluster row.
    pub bytes_per_cluster: usize,
    /// `num_clusters × bytes_per_cluster` bytes of bits.
    pub bits: Vec<u8>,
}

impl BspVisibility {
    /// Whether cluster `to` is potentially visible from cluster `from`.
    /// Clusters out of range (such as -1, solid) see nothing.
    pub fn can_see(&self, from: i32, to: i32) -> bool {
        if from < 0 || to < 0 {
            return false;
        }
        let (from, to) = (from as usize, to as usize);
        if from >= self.num_clusters || to >= self.num_clusters {
            return false;
        }
        self.bits[from * self.bytes_per_cluster + (to >> 3)] & (1 << (to & 7)) != 0
    }
}

/// A whole map file, as stored.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Bsp {
    /// Entity text (without the trailing NUL).
    pub entities: String,
    /// Shaders.
    pub shaders: Vec<BspShader>,
    /// Planes.
    pub planes: Vec<BspPlane>,
    /// Nodes; node 0 is the root.
    pub nodes: Vec<BspNode>,
    /// Leafs.
    pub leafs: Vec<BspLeaf>,
    /// Surface indexes referenced by the leafs.
    pub leaf_surfaces: Vec<i32>,
    /// Brush indexes referenced by the leafs.
    pub leaf_brushes: Vec<i32>,
    /// Models; model 0 is the world.
    pub models: Vec<BspModel>,
    /// Brushes.
    pub brushes: Vec<BspBrush>,
    /// Brush sides.
    pub brush_sides: Vec<BspBrushSide>,
    /// Vertices.
    pub vertices: Vec<BspVertex>,
    /// Indexes.
    pub indexes: Vec<i32>,
    /// Fogs.
    pub fogs: Vec<BspFog>,
    /// Draw surfaces.
    pub surfaces: Vec<BspSurface>,
    /// Light maps.
    pub lightmaps: Vec<Lightmap>,
    /// Light grid, 8 bytes per cell, kept raw.
    pub light_grid: Vec<u8>,
    /// Visibility, if the map was compiled with it.
    pub visibility: Option<BspVisibility>,
}

/// Little-endian reader over one record.
struct Rec<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Rec<'a> {
    fn new(b: &'a [u8]) -> Self {
        Rec { b, pos: 0 }
    }
    fn bytes<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        out.copy_from_slice(&self.b[self.pos..self.pos + N]);
        self.pos += N;
        out
    }
    fn i32(&mut self) -> i32 {
        i32::from_le_bytes(self.bytes())
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.bytes())
    }
    fn vec2(&mut self) -> Vec2 {
        Vec2::new(self.f32(), self.f32())
    }
    fn vec3(&mut self) -> Vec3 {
        Vec3::new(self.f32(), self.f32(), self.f32())
    }
    fn ivec3(&mut self) -> [i32; 3] {
        [self.i32(), self.i32(), self.i32()]
    }
    fn name64(&mut self) -> String {
        let raw: [u8; 64] = self.bytes();
        let end = raw.iter().position(|&c| c == 0).unwrap_or(64);
        String::from_utf8_lossy(&raw[..end]).into_owned()
    }
}

/// Checks that `count` elements starting at `first` lie inside `0..limit`.
fn check_range(
    lump: Lump,
    record: usize,
    field: &'static str,
    first: i32,
    count: i32,
    limit: usize,
) -> Result<(), BspError> {
    let ok = first >= 0 && count >= 0 && (first as i64 + count as i64) <= limit as i64;
    if ok {
        Ok(())
    } else {
        Err(BspError::BadRange {
            lump,
            record,
            field,
            first: first as i64,
            count: count as i64,
            limit,
        })
    }
}

fn check_index(
    lump: Lump,
    record: usize,
    field: &'static str,
    value: i32,
    limit: usize,
) -> Result<(), BspError> {
    if value >= 0 && (value as usize) < limit {
        Ok(())
    } else {
        Err(BspError::BadIndex {
            lump,
            record,
            field,
            value: value as i64,
            limit,
        })
    }
}

/// Reads the header and the lump directory: each lump's bytes, checked to
/// lie inside the file and to be a whole number of records.
fn read_directory(data: &[u8]) -> Result<[&[u8]; 17], BspError> {
    if data.len() < HEADER_BYTES {
        return Err(BspError::TooShort { len: data.len() });
    }
    let mut header = Rec::new(&data[..HEADER_BYTES]);
    let magic: [u8; 4] = header.bytes();
    if magic != MAGIC {
        return Err(BspError::BadMagic { magic });
    }
    let version = header.i32();
    if version != VERSION {
        return Err(BspError::BadVersion { version });
    }
    let mut lumps: [&[u8]; 17] = [&[]; 17];
    for lump in Lump::ALL {
        let offset = header.i32() as i64;
        let length = header.i32() as i64;
        let end = offset + length;
        if offset < 0 || length < 0 || end > data.len() as i64 {
            return Err(BspError::LumpOutOfFile {
                lump,
                offset,
                length,
                file_len: data.len(),
            });
        }
        let size = lump.record_size();
        if !(length as usize).is_multiple_of(size) {
            return Err(BspError::LumpNotWhole {
                lump,
                length: length as usize,
                record_size: size,
            });
        }
        lumps[lump as usize] = &data[offset as usize..end as usize];
    }
    Ok(lumps)
}

/// The records of one lump of the directory, each read by `read`.
fn read_records<'a, T>(
    lumps: &[&'a [u8]; 17],
    lump: Lump,
    read: impl FnMut(Rec<'a>) -> T,
) -> Vec<T> {
    lumps[lump as usize]
        .chunks_exact(lump.record_size())
        .map(Rec::new)
        .map(read)
        .collect()
}

/// The entity text: the lump up to its first NUL.
fn read_entities(raw: &[u8]) -> String {
    let end = raw.iter().position(|&c| c == 0).unwrap_or(raw.len());
    String::from_utf8_lossy(&raw[..end]).into_owned()
}

/// The surfaces lump; a surface type out of range is an error.
fn read_surfaces(raw: &[u8]) -> Result<Vec<BspSurface>, BspError> {
    let mut surfaces = Vec::with_capacity(raw.len() / Lump::Surfaces.record_size());
    for (i, r) in raw
        .chunks_exact(Lump::Surfaces.record_size())
        .map(Rec::new)
        .enumerate()
    {
        surfaces.push(BspSurface::read(i, r)?);
    }
    Ok(surfaces)
}

/// The light-map lump: 128 × 128 RGB8 maps.
fn read_lightmaps(raw: &[u8]) -> Vec<Lightmap> {
    raw.chunks_exact(LIGHTMAP_BYTES)
        .map(|c| Lightmap {
            width: LIGHTMAP_SIZE,
            height: LIGHTMAP_SIZE,
            rgb: c.to_vec(),
        })
        .collect()
}

/// One lump written from its records, each by `write`.
fn write_records<T>(records: &[T], write: impl Fn(&T, &mut Vec<u8>)) -> Vec<u8> {
    let mut w = Vec::new();
    for r in records {
        write(r, &mut w);
    }
    w
}

/// A lump of `i32`s written.
fn write_i32s(v: &[i32]) -> Vec<u8> {
    let mut w = Vec::new();
    put_i32s(&mut w, v);
    w
}

/// The entity lump, with the trailing NUL the game expects.
fn write_entities(entities: &str) -> Vec<u8> {
    let mut w = entities.as_bytes().to_vec();
    w.push(0);
    w
}

/// The light-map lump. Only lump-sized light maps fit it; others are
/// external images, not part of the file.
fn write_lightmaps(lightmaps: &[Lightmap]) -> Vec<u8> {
    let mut w = Vec::new();
    for l in lightmaps {
        if l.rgb.len() == LIGHTMAP_BYTES {
            w.extend_from_slice(&l.rgb);
        }
    }
    w
}

/// The visibility lump (empty for a map with no visibility).
fn write_visibility(visibility: Option<&BspVisibility>) -> Vec<u8> {
    let mut w = Vec::new();
    if let Some(v) = visibility {
        put_i32s(&mut w, &[v.num_clusters as i32, v.bytes_per_cluster as i32]);
        w.extend_from_slice(&v.bits);
    }
    w
}

/// The whole file from its lumps: header, directory, then the lumps in
/// directory order, each padded to 4 bytes.
fn write_file(lumps: &[Vec<u8>; 17]) -> Vec<u8> {
    let mut out =
        Vec::with_capacity(HEADER_BYTES + lumps.iter().map(|l| l.len() + 3).sum::<usize>());
    out.extend_from_slice(&MAGIC);
    put_i32s(&mut out, &[VERSION]);
    let mut offset = HEADER_BYTES;
    for l in lumps {
        put_i32s(&mut out, &[offset as i32, l.len() as i32]);
        offset += l.len().next_multiple_of(4);
    }
    for l in lumps {
        out.extend_from_slice(l);
        out.resize(out.len().next_multiple_of(4), 0);
    }
    out
}

// Each record's layout, read and written in one place (the table at the top
// of this file gives the sizes).

impl BspShader {
    fn read(mut r: Rec<'_>) -> Self {
        BspShader {
            name: r.name64(),
            surface_flags: r.i32(),
            content_flags: r.i32(),
        }
    }
    fn write(&self, w: &mut Vec<u8>) {
        put_name(w, &self.name);
        put_i32s(w, &[self.surface_flags, self.content_flags]);
    }
}

impl BspPlane {
    fn read(mut r: Rec<'_>) -> Self {
        BspPlane {
            normal: r.vec3(),
            dist: r.f32(),
        }
    }
    fn write(&self, w: &mut Vec<u8>) {
        put_vec3(w, self.normal);
        put_f32(w, self.dist);
    }
}

impl BspNode {
    fn read(mut r: Rec<'_>) -> Self {
        BspNode {
            plane: r.i32(),
            children: [r.i32(), r.i32()],
            mins: r.ivec3(),
            maxs: r.ivec3(),
        }
    }
    fn write(&self, w: &mut Vec<u8>) {
        put_i32s(w, &[self.plane, self.children[0], self.children[1]]);
        put_i32s(w, &self.mins);
        put_i32s(w, &self.maxs);
    }
}

impl BspLeaf {
    fn read(mut r: Rec<'_>) -> Self {
        BspLeaf {
            cluster: r.i32(),
            area: r.i32(),
            mins: r.ivec3(),
            maxs: r.ivec3(),
            first_leaf_surface: r.i32(),
            num_leaf_surfaces: r.i32(),
            first_leaf_brush: r.i32(),
            num_leaf_brushes: r.i32(),
        }
    }
    fn write(&self, w: &mut Vec<u8>) {
        put_i32s(w, &[self.cluster, self.area]);
        put_i32s(w, &self.mins);
        put_i32s(w, &self.maxs);
        put_i32s(
            w,
            &[
                self.first_leaf_surface,
                self.num_leaf_surfaces,
                self.first_leaf_brush,
                self.num_leaf_brushes,
            ],
        );
    }
}

impl BspModel {
    fn read(mut r: Rec<'_>) -> Self {
        BspModel {
            mins: r.vec3(),
            maxs: r.vec3(),
            first_surface: r.i32(),
            num_surfaces: r.i32(),
            first_brush: r.i32(),
            num_brushes: r.i32(),
        }
    }
    fn write(&self, w: &mut Vec<u8>) {
        put_vec3(w, self.mins);
        put_vec3(w, self.maxs);
        put_i32s(
            w,
            &[
                self.first_surface,
                self.num_surfaces,
                self.first_brush,
                self.num_brushes,
            ],
        );
    }
}

impl BspBrush {
    fn read(mut r: Rec<'_>) -> Self {
        BspBrush {
            first_side: r.i32(),
            num_sides: r.i32(),
            shader: r.i32(),
        }
    }
    fn write(&self, w: &mut Vec<u8>) {
        put_i32s(w, &[self.first_side, self.num_sides, self.shader]);
    }
}

impl BspBrushSide {
    fn read(mut r: Rec<'_>) -> Self {
        BspBrushSide {
            plane: r.i32(),
            shader: r.i32(),
        }
    }
    fn write(&self, w: &mut Vec<u8>) {
        put_i32s(w, &[self.plane, self.shader]);
    }
}

impl BspVertex {
    fn read(mut r: Rec<'_>) -> Self {
        BspVertex {
            position: r.vec3(),
            st: r.vec2(),
            lightmap: r.vec2(),
            normal: r.vec3(),
            color: r.bytes(),
        }
    }
    fn write(&self, w: &mut Vec<u8>) {
        put_vec3(w, self.position);
        put_f32(w, self.st.x);
        put_f32(w, self.st.y);
        put_f32(w, self.lightmap.x);
        put_f32(w, self.lightmap.y);
        put_vec3(w, self.normal);
        w.extend_from_slice(&self.color);
    }
}

impl BspFog {
    fn read(mut r: Rec<'_>) -> Self {
        BspFog {
            shader: r.name64(),
            brush: r.i32(),
            visible_side: r.i32(),
        }
    }
    fn write(&self, w: &mut Vec<u8>) {
        put_name(w, &self.shader);
        put_i32s(w, &[self.brush, self.visible_side]);
    }
}

impl BspSurface {
    /// Reads surface `record`; its type must be one of the five.
    fn read(record: usize, mut r: Rec<'_>) -> Result<Self, BspError> {
        let shader = r.i32();
        let fog = r.i32();
        let ty = r.i32();
        let surface_type = SurfaceType::from_i32(ty).ok_or(BspError::BadIndex {
            lump: Lump::Surfaces,
            record,
            field: "surface type",
            value: ty as i64,
            limit: 5,
        })?;
        Ok(BspSurface {
            shader,
            fog,
            surface_type,
            first_vertex: r.i32(),
            num_vertices: r.i32(),
            first_index: r.i32(),
            num_indexes: r.i32(),
            lightmap: r.i32(),
            lightmap_origin_xy: [r.i32(), r.i32()],
            lightmap_size: [r.i32(), r.i32()],
            lightmap_origin: r.vec3(),
            lightmap_vecs: [r.vec3(), r.vec3(), r.vec3()],
            patch_width: r.i32(),
            patch_height: r.i32(),
        })
    }
    fn write(&self, w: &mut Vec<u8>) {
        put_i32s(
            w,
            &[
                self.shader,
                self.fog,
                self.surface_type.to_i32(),
                self.first_vertex,
                self.num_vertices,
                self.first_index,
                self.num_indexes,
                self.lightmap,
                self.lightmap_origin_xy[0],
                self.lightmap_origin_xy[1],
                self.lightmap_size[0],
                self.lightmap_size[1],
            ],
        );
        put_vec3(w, self.lightmap_origin);
        for v in self.lightmap_vecs {
            put_vec3(w, v);
        }
        put_i32s(w, &[self.patch_width, self.patch_height]);
    }
}

impl Bsp {
    /// Reads and checks a whole `.bsp` file.
    pub fn parse(data: &[u8]) -> Result<Bsp, BspError> {
        use Lump as L;
        let lumps = read_directory(data)?;
        let bsp = Bsp {
            entities: read_entities(lumps[L::Entities as usize]),
            shaders: read_records(&lumps, L::Shaders, BspShader::read),
            planes: read_records(&lumps, L::Planes, BspPlane::read),
            nodes: read_records(&lumps, L::Nodes, BspNode::read),
            leafs: read_records(&lumps, L::Leafs, BspLeaf::read),
            leaf_surfaces: read_records(&lumps, L::LeafSurfaces, |mut r| r.i32()),
            leaf_brushes: read_records(&lumps, L::LeafBrushes, |mut r| r.i32()),
            models: read_records(&lumps, L::Models, BspModel::read),
            brushes: read_records(&lumps, L::Brushes, BspBrush::read),
            brush_sides: read_records(&lumps, L::BrushSides, BspBrushSide::read),
            vertices: read_records(&lumps, L::Vertices, BspVertex::read),
            indexes: read_records(&lumps, L::Indexes, |mut r| r.i32()),
            fogs: read_records(&lumps, L::Fogs, BspFog::read),
            surfaces: read_surfaces(lumps[L::Surfaces as usize])?,
            lightmaps: read_lightmaps(lumps[L::Lightmaps as usize]),
            light_grid: lumps[L::LightGrid as usize].to_vec(),
            visibility: parse_visibility(lumps[L::Visibility as usize])?,
        };
        bsp.validate()?;
        Ok(bsp)
    }

    /// Checks every cross reference. [`Bsp::parse`] calls it; call it again
    /// after building or editing a `Bsp` by hand.
    pub fn validate(&self) -> Result<(), BspError> {
        self.validate_nodes()?;
        self.validate_leafs()?;
        self.validate_models_and_brushes()?;
        self.validate_surfaces()?;
        if let Some(v) = &self.visibility {
            check_visibility(v)?;
        }
        Ok(())
    }

    /// Each node's plane and children (a child leaf is `-(child + 1)`).
    fn validate_nodes(&self) -> Result<(), BspError> {
        use Lump as L;
        for (i, n) in self.nodes.iter().enumerate() {
            check_index(L::Nodes, i, "plane", n.plane, self.planes.len())?;
            for &c in &n.children {
                if c >= 0 {
                    check_index(L::Nodes, i, "child node", c, self.nodes.len())?;
                } else {
                    // -(c + 1) without overflow for i32::MIN.
                    let leaf = -(c as i64 + 1);
                    if leaf >= self.leafs.len() as i64 {
                        return Err(BspError::BadIndex {
                            lump: L::Nodes,
                            record: i,
                            field: "child leaf",
                            value: leaf,
                            limit: self.leafs.len(),
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// Each leaf's cluster and ranges, and the leaf-surface and leaf-brush
    /// entries they point into.
    fn validate_leafs(&self) -> Result<(), BspError> {
        use Lump as L;
        let clusters = self.visibility.as_ref().map(|v| v.num_clusters);
        for (i, l) in self.leafs.iter().enumerate() {
            if l.cluster < -1 || clusters.is_some_and(|n| l.cluster >= 0 && l.cluster as usize >= n)
            {
                return Err(BspError::BadIndex {
                    lump: L::Leafs,
                    record: i,
                    field: "cluster",
                    value: l.cluster as i64,
                    limit: clusters.unwrap_or(0),
                });
            }
            check_range(
                L::Leafs,
                i,
                "leaf surfaces",
                l.first_leaf_surface,
                l.num_leaf_surfaces,
                self.leaf_surfaces.len(),
            )?;
            check_range(
                L::Leafs,
                i,
                "leaf brushes",
                l.first_leaf_brush,
                l.num_leaf_brushes,
                self.leaf_brushes.len(),
            )?;
        }
        for (i, &s) in self.leaf_surfaces.iter().enumerate() {
            check_index(L::LeafSurfaces, i, "surface", s, self.surfaces.len())?;
        }
        for (i, &b) in self.leaf_brushes.iter().enumerate() {
            check_index(L::LeafBrushes, i, "brush", b, self.brushes.len())?;
        }
        Ok(())
    }

    /// The models' ranges, the brushes' sides and shaders, the sides'
    /// planes and shaders, and the fogs' brushes.
    fn validate_models_and_brushes(&self) -> Result<(), BspError> {
        use Lump as L;
        for (i, m) in self.models.iter().enumerate() {
            check_range(
                L::Models,
                i,
                "surfaces",
                m.first_surface,
                m.num_surfaces,
                self.surfaces.len(),
            )?;
            check_range(
                L::Models,
                i,
                "brushes",
                m.first_brush,
                m.num_brushes,
                self.brushes.len(),
            )?;
        }
        for (i, b) in self.brushes.iter().enumerate() {
            check_range(
                L::Brushes,
                i,
                "sides",
                b.first_side,
                b.num_sides,
                self.brush_sides.len(),
            )?;
            check_index(L::Brushes, i, "shader", b.shader, self.shaders.len())?;
        }
        for (i, s) in self.brush_sides.iter().enumerate() {
            check_index(L::BrushSides, i, "plane", s.plane, self.planes.len())?;
            check_index(L::BrushSides, i, "shader", s.shader, self.shaders.len())?;
        }
        for (i, f) in self.fogs.iter().enumerate() {
            if f.brush != -1 {
                check_index(L::Fogs, i, "brush", f.brush, self.brushes.len())?;
            }
        }
        Ok(())
    }

    /// Each surface's shader and ranges, what the surfaces use together, and
    /// each one's shape ([`Bsp::validate_surface_shape`]).
    fn validate_surfaces(&self) -> Result<(), BspError> {
        use Lump as L;
        // What the surfaces may use together (see `BspError::Overshared`):
        // every vertex about twice, and as many indexes as six for each
        // vertex (a mesh's triangles, about twice its vertices) plus those
        // stored. Compiled maps use each vertex once and at most three
        // indexes a vertex.
        let vertex_limit = 2 * self.vertices.len() as u64;
        let index_limit = 6 * self.vertices.len() as u64 + self.indexes.len() as u64;
        let (mut vertices_used, mut indexes_used) = (0u64, 0u64);
        for (i, s) in self.surfaces.iter().enumerate() {
            check_index(L::Surfaces, i, "shader", s.shader, self.shaders.len())?;
            // The fog index is not checked: real maps (aggressor) store fog 0
            // with no fog lump, and nothing here reads fogs.
            check_range(
                L::Surfaces,
                i,
                "vertices",
                s.first_vertex,
                s.num_vertices,
                self.vertices.len(),
            )?;
            check_range(
                L::Surfaces,
                i,
                "indexes",
                s.first_index,
                s.num_indexes,
                self.indexes.len(),
            )?;
            vertices_used += s.num_vertices as u64;
            indexes_used += s.num_indexes as u64;
            for (what, used, limit, stored) in [
                ("vertices", vertices_used, vertex_limit, self.vertices.len()),
                ("indexes", indexes_used, index_limit, self.indexes.len()),
            ] {
                if used > limit {
                    return Err(BspError::Overshared {
                        record: i,
                        what,
                        used,
                        limit,
                        stored,
                    });
                }
            }
            // The light-map index is not checked against the lump: a map
            // compiled with `-external` keeps its light maps in image files
            // beside it and leaves the lump empty. The loader resolves each
            // index ([`crate::lightmaps`]) and lights flat, with a warning,
            // what it cannot find.
            self.validate_surface_shape(i, s)?;
        }
        Ok(())
    }

    /// Surface `record`'s shape, its ranges already checked: a patch's grid
    /// matches its vertices; a polygon's or mesh's indexes are whole
    /// triangles of its own vertices.
    fn validate_surface_shape(&self, record: usize, s: &BspSurface) -> Result<(), BspError> {
        use Lump as L;
        match s.surface_type {
            SurfaceType::Patch => {
                let (w, h) = (s.patch_width, s.patch_height);
                let grid_ok = w >= 3 && h >= 3 && w % 2 == 1 && h % 2 == 1;
                if !grid_ok || (w as i64) * (h as i64) != s.num_vertices as i64 {
                    return Err(BspError::BadPatch {
                        record,
                        width: w,
                        height: h,
                        vertices: s.num_vertices,
                    });
                }
            }
            SurfaceType::Planar | SurfaceType::TriangleSoup => {
                if s.num_indexes % 3 != 0 {
                    return Err(BspError::BadRange {
                        lump: L::Surfaces,
                        record,
                        field: "indexes (not whole triangles)",
                        first: s.first_index as i64,
                        count: s.num_indexes as i64,
                        limit: self.indexes.len(),
                    });
                }
                let first = s.first_index as usize;
                for k in first..first + s.num_indexes as usize {
                    check_index(
                        L::Indexes,
                        k,
                        "vertex",
                        self.indexes[k],
                        s.num_vertices as usize,
                    )?;
                }
            }
            SurfaceType::Bad | SurfaceType::Flare => {}
        }
        Ok(())
    }

    /// The indexes of surface `s`'s triangles, relative to its first vertex.
    pub fn surface_indexes(&self, s: &BspSurface) -> &[i32] {
        let first = s.first_index as usize;
        &self.indexes[first..first + s.num_indexes as usize]
    }

    /// The vertices of surface `s`.
    pub fn surface_vertices(&self, s: &BspSurface) -> &[BspVertex] {
        let first = s.first_vertex as usize;
        &self.vertices[first..first + s.num_vertices as usize]
    }

    /// Writes the map in the IBSP v46 layout (lumps in directory order, each
    /// padded to 4 bytes). `Bsp::parse(&bsp.to_bytes())` gives `bsp` back.
    pub fn to_bytes(&self) -> Vec<u8> {
        let lumps: [Vec<u8>; 17] = [
            write_entities(&self.entities),
            write_records(&self.shaders, BspShader::write),
            write_records(&self.planes, BspPlane::write),
            write_records(&self.nodes, BspNode::write),
            write_records(&self.leafs, BspLeaf::write),
            write_i32s(&self.leaf_surfaces),
            write_i32s(&self.leaf_brushes),
            write_records(&self.models, BspModel::write),
            write_records(&self.brushes, BspBrush::write),
            write_records(&self.brush_sides, BspBrushSide::write),
            write_records(&self.vertices, BspVertex::write),
            write_i32s(&self.indexes),
            write_records(&self.fogs, BspFog::write),
            write_records(&self.surfaces, BspSurface::write),
            write_lightmaps(&self.lightmaps),
            self.light_grid.clone(),
            write_visibility(self.visibility.as_ref()),
        ];
        write_file(&lumps)
    }
}

fn parse_visibility(raw: &[u8]) -> Result<Option<BspVisibility>, BspError> {
    if raw.is_empty() {
        return Ok(None);
    }
    if raw.len() < 8 {
        return Err(BspError::BadVisibility {
            reason: format!("{} bytes, shorter than its 8-byte header", raw.len()),
        });
    }
    let mut r = Rec::new(raw);
    let n = r.i32();
    let bpc = r.i32();
    if n < 0 || bpc < 0 {
        return Err(BspError::BadVisibility {
            reason: format!("negative counts: {n} clusters, {bpc} bytes per cluster"),
        });
    }
    let need = (n as u64) * (bpc as u64);
    if need > (raw.len() - 8) as u64 {
        return Err(BspError::BadVisibility {
            reason: format!(
                "{n} clusters × {bpc} bytes exceed the lump's {} bytes",
                raw.len() - 8
            ),
        });
    }
    let vis = BspVisibility {
        num_clusters: n as usize,
        bytes_per_cluster: bpc as usize,
        bits: raw[8..8 + need as usize].to_vec(),
    };
    check_visibility(&vis)?;
    Ok(Some(vis))
}

fn check_visibility(v: &BspVisibility) -> Result<(), BspError> {
    if v.bytes_per_cluster * 8 < v.num_clusters {
        return Err(BspError::BadVisibility {
            reason: format!(
                "{} bytes per cluster cannot hold {} cluster bits",
                v.bytes_per_cluster, v.num_clusters
            ),
        });
    }
    if v.bits.len() != v.num_clusters * v.bytes_per_cluster {
        return Err(BspError::BadVisibility {
            reason: format!(
                "{} bytes of bits for {} clusters",
                v.bits.len(),
                v.num_clusters
            ),
        });
    }
    Ok(())
}

fn put_i32s(w: &mut Vec<u8>, v: &[i32]) {
    for x in v {
        w.extend_from_slice(&x.to_le_bytes());
    }
}

fn put_f32(w: &mut Vec<u8>, x: f32) {
    w.extend_from_slice(&x.to_le_bytes());
}

fn put_vec3(w: &mut Vec<u8>, v: Vec3) {
    put_f32(w, v.x);
    put_f32(w, v.y);
    put_f32(w, v.z);
}

fn put_name(w: &mut Vec<u8>, name: &str) {
    let mut raw = [0u8; 64];
    let b = name.as_bytes();
    let n = b.len().min(63);
    raw[..n].copy_from_slice(&b[..n]);
    w.extend_from_slice(&raw);
}
