//! The map argument of `run`, `trace`, `view`, `inspect` and `sweep`: a
//! `.bsp` file on disk, `builtin` (the scene made in code), or a name looked
//! up as `maps/NAME.bsp` in the base folder of `.pk3` files. What was given
//! is checked here, before any loading, so that a mistake is reported as
//! what was given and what was expected (with the closest map name, for a
//! name that is not there).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use surfcache_world::{Assets, default_base};

/// The name of the built-in scene, the same in every command that takes a
/// map (a map of that name in a base folder is reached as a path instead).
pub const BUILTIN: &str = "builtin";

/// What a map argument names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MapArg {
    /// The built-in scene ([`BUILTIN`]).
    Builtin,
    /// A `.bsp` file on disk.
    File(PathBuf),
    /// A name in the base folder (`oa_dm1`).
    Name(String),
}

/// What a map argument should be, for error messages.
const EXPECTED: &str = "a map is a `.bsp` file, `builtin` (the built-in scene), or a name such \
                        as `oa_dm1` looked up as maps/NAME.bsp in the base folder";

impl MapArg {
    /// Reads `map`: `builtin` is the built-in scene; anything with a folder
    /// separator or an extension is a path, which must be a regular `.bsp`
    /// file; anything else is a name (a file `oa_dm1` in the current folder
    /// is not looked at: `./oa_dm1` would be).
    pub fn parse(map: &str) -> Result<MapArg> {
        if map == BUILTIN {
            return Ok(MapArg::Builtin);
        }
        let path = Path::new(map);
        let looks_like_path = map.contains('/')
            || map.contains(std::path::MAIN_SEPARATOR)
            || path.extension().is_some();
        if !looks_like_path {
            if map.is_empty() {
                bail!("the map name is empty; {EXPECTED}");
            }
            return Ok(MapArg::Name(map.to_string()));
        }
        let meta = match std::fs::metadata(path) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                bail!("{map}: no such file; {EXPECTED}")
            }
            Err(e) => return Err(e).with_context(|| format!("reading {map}")),
        };
        if meta.is_dir() {
            bail!(
                "{map} is a folder, not a map; {EXPECTED} (a folder of .pk3 files is passed as \
                 --base)"
            );
        }
        if !meta.is_file() {
            bail!("{map} is not a regular file; {EXPECTED}");
        }
        if !path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("bsp"))
        {
            bail!("{map} is not a `.bsp` file (a Quake 3 map, IBSP version 46); {EXPECTED}");
        }
        Ok(MapArg::File(path.to_path_buf()))
    }

    /// The map as the world crate's loaders take it.
    pub fn as_loader_arg(&self) -> String {
        match self {
            MapArg::Builtin => BUILTIN.to_string(),
            MapArg::File(p) => p.to_string_lossy().into_owned(),
            MapArg::Name(n) => n.clone(),
        }
    }

    /// Opens what the map needs: the base folder (`--base`, else
    /// `$SURFCACHE_BASE`, else Debian's OpenArena folder) for a name, which
    /// must hold it; for a file, the base folder if there is one (for its
    /// textures), else none (every texture a placeholder); for the built-in
    /// scene, none.
    pub fn open_assets(&self, base: Option<&Path>) -> Result<Assets> {
        match self {
            MapArg::Builtin => Ok(Assets::none()),
            MapArg::File(_) => match default_base(base) {
                Some(b) => open_folder(&b),
                None => Ok(Assets::none()),
            },
            MapArg::Name(name) => {
                let (b, assets) = open_base(base, &format!("to look map `{name}` up in"))?;
                let names = assets.map_names();
                if !names.iter().any(|n| n.eq_ignore_ascii_case(name)) {
                    let listed = if names.is_empty() {
                        "it holds no maps/*.bsp".to_string()
                    } else {
                        let flag =
                            base.map_or(String::new(), |b| format!(" --base {}", b.display()));
                        let list = format!(
                            "`surfcache maps{flag}` lists the {} maps it holds",
                            names.len()
                        );
                        match closest(name, &names) {
                            Some(near) => format!("did you mean `{near}`? ({list})"),
                            None => list,
                        }
                    };
                    bail!(
                        "map `{name}` is not in base folder {} (looked up as maps/{name}.bsp); \
                         {listed}",
                        b.display()
                    );
                }
                Ok(assets)
            }
        }
    }
}

/// Opens the base folder of `.pk3` files (`--base`, else `$SURFCACHE_BASE`,
/// else Debian's OpenArena folder), saying what it was wanted `for` when
/// there is none.
pub fn open_base(base: Option<&Path>, what_for: &str) -> Result<(PathBuf, Assets)> {
    let Some(b) = default_base(base) else {
        bail!(
            "no base folder {what_for}: pass --base DIR (the folder of .pk3 files), set \
             SURFCACHE_BASE, or install the openarena packages"
        );
    };
    let assets = open_folder(&b)?;
    Ok((b, assets))
}

fn open_folder(b: &Path) -> Result<Assets> {
    Assets::open(b).context("opening the base folder")
}

/// The map name of `names` closest to `given` (case aside): one that
/// contains it, or is within a few edits of it (a third of its length, at
/// least 2); the fewest edits first, then the first in order.
pub fn closest<'a>(given: &str, names: &'a [String]) -> Option<&'a str> {
    let given = given.to_ascii_lowercase();
    let limit = (given.chars().count() / 3).max(2);
    names
        .iter()
        .map(|n| (edit_distance(&given, &n.to_ascii_lowercase()), n))
        .filter(|(d, n)| *d <= limit || n.to_ascii_lowercase().contains(&given))
        .min_by_key(|&(d, _)| d)
        .map(|(_, n)| n.as_str())
}

/// The Levenshtein distance of `a` and `b`: the fewest characters inserted,
/// removed or replaced to make one the other.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    // One row of the table at a time: row[j] is the distance of a's prefix
    // so far to b's first j characters.
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let replace = diagonal + usize::from(ca != cb);
            diagonal = row[j + 1];
            row[j + 1] = replace.min(row[j] + 1).min(row[j + 1] + 1);
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_and_names_are_told_apart_and_bad_paths_say_what_was_given() {
        assert_eq!(
            MapArg::parse("oa_dm1").unwrap(),
            MapArg::Name("oa_dm1".into())
        );
        assert_eq!(MapArg::parse("builtin").unwrap(), MapArg::Builtin);
        let e = format!("{:#}", MapArg::parse("notes.txt").unwrap_err());
        assert!(e.starts_with("notes.txt: no such file"), "{e}");
        let dir = std::env::temp_dir().join(format!("surfcache-map-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let txt = dir.join("notes.txt");
        std::fs::write(&txt, "hello").unwrap();
        let bsp = dir.join("small.BSP");
        std::fs::write(&bsp, "IBSP").unwrap();
        assert_eq!(
            MapArg::parse(bsp.to_str().unwrap()).unwrap(),
            MapArg::File(bsp.clone())
        );
        for (given, expect) in [
            (dir.join("missing.bsp"), "no such file"),
            (dir.clone(), "is a folder"),
            (PathBuf::from("/dev/null"), "not a regular file"),
            (txt, "is not a `.bsp` file"),
        ] {
            let g = given.to_str().unwrap();
            let e = format!("{:#}", MapArg::parse(g).unwrap_err());
            assert!(e.starts_with(g) && e.contains(expect), "{g}: {e}");
            assert!(
                !e.contains(&format!("maps/{g}")),
                "{g}: not looked up as a name: {e}"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_closest_name_is_a_few_edits_away_or_contains_what_was_given() {
        assert_eq!(edit_distance("oa_dm11", "oa_dm1"), 1);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        let names: Vec<String> = ["am_galmevish", "oa_dm1", "oa_dm2", "oa_ctf2"]
            .map(String::from)
            .to_vec();
        assert_eq!(closest("oa_dm11", &names), Some("oa_dm1"));
        assert_eq!(closest("OA_DM2", &names), Some("oa_dm2"));
        assert_eq!(closest("galmev", &names), Some("am_galmevish"));
        assert_eq!(closest("nothing_like_it", &names), None);
    }
}
