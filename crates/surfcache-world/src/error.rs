//! Typed errors: who caused them, and where.
//!
//! Everything a file can cause is one of these; panics are reserved for
//! misuse of the API by the calling code.

use std::path::PathBuf;

use crate::bsp::Lump;

/// A file could not be found or read from the search path.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FileError {
    /// The operating system refused a read. The message names the file;
    /// what the system said is the [`source`](std::error::Error::source)
    /// (`{:#}` in anyhow prints both, once each).
    #[error("{}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A `.pk3` is not a readable zip archive, or one member could not be
    /// decompressed.
    #[error("{}: not a readable zip archive: {message}", path.display())]
    Zip {
        /// The archive (and member, where known).
        path: PathBuf,
        /// What the zip reader said.
        message: String,
    },
    /// No archive or folder of the search path holds the name.
    #[error("{name}: not found in the search path")]
    NotFound {
        /// The normalised name looked up.
        name: String,
    },
    /// The file is larger than [`crate::ReadLimits::max_file_bytes`].
    #[error("{name}: {size} bytes exceed the limit of {limit} bytes for one file")]
    TooLarge {
        /// The file.
        name: String,
        /// Its declared or actual size.
        size: u64,
        /// The limit in force.
        limit: u64,
    },
}

/// A `.bsp` file breaks the IBSP version 46 format.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum BspError {
    /// The file is shorter than its header.
    #[error("file of {len} bytes is shorter than the 144-byte IBSP header")]
    TooShort {
        /// Length of the file.
        len: usize,
    },
    /// The file does not start with `IBSP`.
    #[error("not an IBSP file (magic {magic:?})")]
    BadMagic {
        /// The first four bytes.
        magic: [u8; 4],
    },
    /// A version other than 46 (Quake 3, OpenArena).
    #[error("IBSP version {version} (only 46 is read)")]
    BadVersion {
        /// The version found.
        version: i32,
    },
    /// A lump's offset and length do not lie inside the file.
    #[error(
        "lump {lump}: offset {offset} length {length} lies outside the file of {file_len} bytes"
    )]
    LumpOutOfFile {
        /// The lump.
        lump: Lump,
        /// Its offset.
        offset: i64,
        /// Its length.
        length: i64,
        /// The file length.
        file_len: usize,
    },
    /// A lump's length is not a whole number of records.
    #[error("lump {lump}: length {length} is not a multiple of its {record_size}-byte record")]
    LumpNotWhole {
        /// The lump.
        lump: Lump,
        /// Its length.
        length: usize,
        /// Size of one record.
        record_size: usize,
    },
    /// A record refers to something that does not exist.
    #[error("lump {lump}, record {record}: {field} = {value} is out of range 0..{limit}")]
    BadIndex {
        /// The lump holding the record.
        lump: Lump,
        /// Index of the record.
        record: usize,
        /// The field.
        field: &'static str,
        /// Its value.
        value: i64,
        /// The number of things it may refer to.
        limit: usize,
    },
    /// A record's range (first, count) does not fit.
    #[error(
        "lump {lump}, record {record}: {field} range {first}+{count} is out of range 0..{limit}"
    )]
    BadRange {
        /// The lump holding the record.
        lump: Lump,
        /// Index of the record.
        record: usize,
        /// The field pair.
        field: &'static str,
        /// First element.
        first: i64,
        /// Number of elements.
        count: i64,
        /// The number of elements that exist.
        limit: usize,
    },
    /// A Bézier patch whose control grid is not odd × odd (at least 3 × 3) or
    /// does not match its vertex count.
    #[error("lump surfaces, record {record}: patch grid {width}x{height} with {vertices} vertices")]
    BadPatch {
        /// Index of the surface.
        record: usize,
        /// Control points across.
        width: i32,
        /// Control points down.
        height: i32,
        /// Vertices of the surface.
        vertices: i32,
    },
    /// The surfaces together use more vertices or indexes than the lumps
    /// hold allow: each would be turned into triangles again, so a file
    /// whose surfaces share one range many times asks for work and memory
    /// its size does not justify. (Compiled maps give each surface vertices
    /// of its own, and share index lists a few times over.)
    #[error(
        "lump surfaces, record {record}: the surfaces so far use {used} {what}, more than the {limit} allowed for the {stored} stored"
    )]
    Overshared {
        /// The surface at which the sum passed the limit.
        record: usize,
        /// `"vertices"` or `"indexes"`.
        what: &'static str,
        /// Their sum over the surfaces up to `record`.
        used: u64,
        /// The limit.
        limit: u64,
        /// How many the lump holds.
        stored: usize,
    },
    /// The visibility lump is inconsistent.
    #[error("lump visibility: {reason}")]
    BadVisibility {
        /// What is wrong.
        reason: String,
    },
}

/// Anything that can go wrong loading a scene.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WorldError {
    /// A file could not be read.
    #[error(transparent)]
    File(#[from] FileError),
    /// A map file is malformed.
    /// (The message carries the detail, so it is not repeated as a source.)
    #[error("{map}: {error}")]
    Bsp {
        /// The map's path on disk, or its name in the search path.
        map: String,
        /// What is wrong with it.
        error: BspError,
    },
    /// A map whose surfaces make more pieces or light samples than a map
    /// may have ([`crate::PrepareLimits`]).
    #[error("map `{map}`: its surfaces make {count} {what}, more than the {limit} a map may have")]
    TooLarge {
        /// The map's name.
        map: String,
        /// `"pieces"` or `"light samples"`.
        what: &'static str,
        /// How many it makes (pieces: at least this many).
        count: u64,
        /// The limit.
        limit: u64,
    },
    /// An option is out of its documented range.
    #[error("invalid option: {0}")]
    Option(String),
}

/// A texture image could not be read or decoded. Never fatal: the loader
/// counts it as a `bad_texture` warning and a placeholder stands in.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ImageError {
    /// The file could not be read from the search path.
    #[error(transparent)]
    File(#[from] FileError),
    /// The file's extension names no format the decoder reads.
    #[error("{file}: not a PNG, JPEG or TGA file name")]
    UnknownType {
        /// The file.
        file: String,
    },
    /// The decoder refused the bytes (damaged, unsupported, over the
    /// limits of [`surfcache_texels::decode`]).
    /// (The message carries the detail, so it is not repeated as a source.)
    #[error("{file}: {error}")]
    Decode {
        /// The file.
        file: String,
        /// What the decoder said.
        error: surfcache_texels::decode::DecodeError,
    },
}
