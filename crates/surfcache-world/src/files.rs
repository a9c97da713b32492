//! The pk3 search path: a folder of `.pk3` zip archives, `.pk3dir` folders
//! and loose files.
//!
//! Quake 3 looks a file up by its path (`maps/oa_dm1.bsp`,
//! `textures/base_wall/concrete.jpg`) in every archive of its base folder,
//! whatever the archives are called (`pak0.pk3`, `data.pk3`,
//! `zzz-textures.pk3`). When two archives hold the same path, the archive
//! whose file name sorts later wins (names compared as the engine's
//! `FS_PathCmp` does: case folded, `\` and `:` as `/`); that is how patch
//! archives (`pak6-patch085.pk3`) replace older files. A folder named
//! `NAME.pk3dir` is an archive unpacked: its files are read at their paths
//! inside it, and it takes its place among the archives by its name, as in
//! ioquake3. Loose files in the base folder's other sub-folders win over
//! every archive, as they do in the game, so that a map can be tried
//! without packing it, and a game's data given as a plain folder tree
//! (`maps/`, `textures/`, `scripts/`) is read as it lies.
//!
//! Paths are matched without regard to case and with `\` read as `/`.
//!
//! Every read is bounded by [`ReadLimits::max_file_bytes`]: a zip member that
//! claims a larger size is refused before anything is allocated, and one that
//! lies about its size is cut off at the cap.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::error::FileError;

/// Bounds on what one read may cost.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReadLimits {
    /// The largest file, in bytes, that one read may return (a `.bsp`, an
    /// image, a shader script). Larger files are refused with
    /// [`FileError::TooLarge`].
    ///
    /// Default value: 256 MiB (the largest OpenArena map is under 8 MiB).
    pub max_file_bytes: u64,
}

impl Default for ReadLimits {
    fn default() -> Self {
        ReadLimits {
            max_file_bytes: 256 << 20,
        }
    }
}

/// Where one file of the search path lives.
#[derive(Clone, Debug)]
enum Location {
    /// Member `entry` of archive `archive`.
    Archive { archive: usize, entry: usize },
    /// A loose file on disk.
    Loose(PathBuf),
}

struct Archive {
    path: PathBuf,
    zip: Mutex<zip::ZipArchive<BufReader<File>>>,
}

/// A folder of `.pk3` archives and loose files, searched as the game does.
pub struct SearchPath {
    root: PathBuf,
    archives: Vec<Archive>,
    /// Normalised path → where the winning copy lives.
    index: HashMap<String, Location>,
    limits: ReadLimits,
}

impl std::fmt::Debug for SearchPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SearchPath")
            .field("root", &self.root)
            .field(
                "archives",
                &self.archives.iter().map(|a| &a.path).collect::<Vec<_>>(),
            )
            .field("files", &self.index.len())
            .finish()
    }
}

/// The key the engine sorts archive names by (`FS_PathCmp`): letters
/// upper-cased, `\\` and `:` as `/`.
fn path_order_key(name: &str) -> Vec<u8> {
    name.bytes()
        .map(|c| match c {
            b'\\' | b':' => b'/',
            c => c.to_ascii_uppercase(),
        })
        .collect()
}

/// A path as the index keys it: lower case, forward slashes, no leading `/`.
pub fn normalize_path(path: &str) -> String {
    path.replace('\\', "/")
        .trim_start_matches('/')
        .to_ascii_lowercase()
}

impl SearchPath {
    /// Opens every `*.pk3` in `root` (in sort order of their names) and indexes
    /// the loose files below it.
    pub fn open(root: impl AsRef<Path>) -> Result<SearchPath, FileError> {
        Self::with_limits(root, ReadLimits::default())
    }

    /// [`SearchPath::open`] with explicit read limits.
    pub fn with_limits(
        root: impl AsRef<Path>,
        limits: ReadLimits,
    ) -> Result<SearchPath, FileError> {
        let root = root.as_ref().to_path_buf();
        let io = |e: std::io::Error| FileError::Io {
            path: root.clone(),
            source: e,
        };
        // Archives (`.pk3` files and `.pk3dir` folders) in the engine's
        // order, then the loose folders.
        let mut packs: Vec<(Vec<u8>, PathBuf, bool)> = Vec::new();
        let mut loose = Vec::new();
        for entry in std::fs::read_dir(&root).map_err(io)? {
            let entry = entry.map_err(io)?;
            let path = entry.path();
            let ext = |x: &str| path.extension().is_some_and(|e| e.eq_ignore_ascii_case(x));
            let key = || path_order_key(&entry.file_name().to_string_lossy());
            if ext("pk3") && path.is_file() {
                packs.push((key(), path, false));
            } else if ext("pk3dir") && path.is_dir() {
                packs.push((key(), path, true));
            } else if path.is_dir() {
                loose.push(path);
            }
        }
        packs.sort();
        loose.sort();
        let mut search = SearchPath {
            root: root.clone(),
            archives: Vec::new(),
            index: HashMap::new(),
            limits,
        };
        for (_, path, is_dir) in packs {
            if is_dir {
                search.add_loose_tree(&path, &path)?;
            } else {
                search.add_archive(&path)?;
            }
        }
        for dir in loose {
            search.add_loose_tree(&dir, &root)?;
        }
        Ok(search)
    }

    /// An empty search path (only useful to add archives to by hand).
    pub fn empty(limits: ReadLimits) -> SearchPath {
        SearchPath {
            root: PathBuf::new(),
            archives: Vec::new(),
            index: HashMap::new(),
            limits,
        }
    }

    /// Adds one archive; its files win over those already indexed.
    pub fn add_archive(&mut self, path: &Path) -> Result<(), FileError> {
        let file = File::open(path).map_err(|e| FileError::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        let zip = zip::ZipArchive::new(BufReader::new(file)).map_err(|e| FileError::Zip {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let archive = self.archives.len();
        for (entry, raw) in zip.file_names_raw().enumerate() {
            if raw.ends_with(b"/") {
                continue;
            }
            let name = normalize_path(&String::from_utf8_lossy(raw));
            self.index
                .insert(name, Location::Archive { archive, entry });
        }
        self.archives.push(Archive {
            path: path.to_path_buf(),
            zip: Mutex::new(zip),
        });
        Ok(())
    }

    /// Indexes the files below `dir` at their paths relative to `base`.
    fn add_loose_tree(&mut self, dir: &Path, base: &Path) -> Result<(), FileError> {
        // Depth-first walk; bounded by the file system, not by input data.
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            let rd = std::fs::read_dir(&d).map_err(|e| FileError::Io {
                path: d.clone(),
                source: e,
            })?;
            for entry in rd.flatten() {
                let path = entry.path();
                if path.is_dir() {
                    stack.push(path);
                } else if let Ok(rel) = path.strip_prefix(base) {
                    let name = normalize_path(&rel.to_string_lossy());
                    self.index.insert(name, Location::Loose(path));
                }
            }
        }
        Ok(())
    }

    /// The read limits in force.
    pub fn limits(&self) -> ReadLimits {
        self.limits
    }

    /// The archives, in the order they were added (later ones win).
    pub fn archives(&self) -> impl Iterator<Item = &Path> {
        self.archives.iter().map(|a| a.path.as_path())
    }

    /// Whether `path` exists in the search path.
    pub fn contains(&self, path: &str) -> bool {
        self.index.contains_key(&normalize_path(path))
    }

    /// Every indexed path (normalised) that starts with `prefix` and ends with
    /// `suffix`, sorted.
    pub fn list(&self, prefix: &str, suffix: &str) -> Vec<String> {
        let prefix = normalize_path(prefix);
        let suffix = suffix.to_ascii_lowercase();
        let mut v: Vec<String> = self
            .index
            .keys()
            .filter(|k| k.starts_with(&prefix) && k.ends_with(&suffix))
            .cloned()
            .collect();
        v.sort();
        v
    }

    /// Reads the winning copy of `path`.
    pub fn read(&self, path: &str) -> Result<Vec<u8>, FileError> {
        let key = normalize_path(path);
        let location = self
            .index
            .get(&key)
            .ok_or_else(|| FileError::NotFound { name: key.clone() })?;
        let cap = self.limits.max_file_bytes;
        match location {
            Location::Loose(p) => read_file_capped(p, cap),
            Location::Archive { archive, entry } => {
                let archive = &self.archives[*archive];
                let mut zip = archive.zip.lock().unwrap_or_else(|e| e.into_inner());
                let zerr = |e: zip::result::ZipError| FileError::Zip {
                    path: archive.path.join(&key),
                    message: e.to_string(),
                };
                let file = zip.by_index(*entry).map_err(zerr)?;
                if file.size() > cap {
                    return Err(FileError::TooLarge {
                        name: key,
                        size: file.size(),
                        limit: cap,
                    });
                }
                read_capped(file, &key, cap, file_size_hint(cap))
            }
        }
    }
}

fn file_size_hint(cap: u64) -> usize {
    // Never trust a declared size for the initial allocation beyond a modest one.
    cap.min(1 << 20) as usize
}

fn read_capped(reader: impl Read, name: &str, cap: u64, hint: usize) -> Result<Vec<u8>, FileError> {
    let mut out = Vec::with_capacity(hint);
    reader
        .take(cap.saturating_add(1))
        .read_to_end(&mut out)
        .map_err(|e| FileError::Io {
            path: PathBuf::from(name),
            source: e,
        })?;
    if out.len() as u64 > cap {
        return Err(FileError::TooLarge {
            name: name.to_string(),
            size: out.len() as u64,
            limit: cap,
        });
    }
    Ok(out)
}

/// Reads a file from disk, refusing files larger than `cap` bytes.
pub fn read_file_capped(path: &Path, cap: u64) -> Result<Vec<u8>, FileError> {
    let io = |e: std::io::Error| FileError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let file = File::open(path).map_err(io)?;
    let size = file.metadata().map_err(io)?.len();
    if size > cap {
        return Err(FileError::TooLarge {
            name: path.display().to_string(),
            size,
            limit: cap,
        });
    }
    read_capped(file, &path.display().to_string(), cap, size as usize)
}
