//! The map argument of `run`, `trace`, `inspect` and `sweep`: a `.bsp` file
//! on disk, or a name looked up as `maps/NAME.bsp` in the base folder of
//! `.pk3` files. What was given is checked here, before any loading, so
//! that a mistake is reported as what was given and what was expected.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use surfcache_world::{Assets, default_base};

/// What a map argument names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MapArg {
    /// A `.bsp` file on disk.
    File(PathBuf),
    /// A name in the base folder (`oa_dm1`).
    Name(String),
}

/// What a map argument should be, for error messages.
const EXPECTED: &str = "a map is a `.bsp` file, or a name such as `oa_dm1` looked up as \
                        maps/NAME.bsp in the base folder";

impl MapArg {
    /// Reads `map`: anything with a folder separator or an extension is a
    /// path, which must be a regular `.bsp` file; anything else is a name
    /// (a file `oa_dm1` in the current folder is not looked at: `./oa_dm1`
    /// would be).
    pub fn parse(map: &str) -> Result<MapArg> {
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
            MapArg::File(p) => p.to_string_lossy().into_owned(),
            MapArg::Name(n) => n.clone(),
        }
    }

    /// Opens what the map needs: the base folder (`--base`, else
    /// `$SURFCACHE_BASE`, else Debian's OpenArena folder) for a name, which
    /// must hold it; for a file, the base folder if there is one (for its
    /// textures), else none (every texture a placeholder).
    pub fn open_assets(&self, base: Option<&Path>) -> Result<Assets> {
        let base = default_base(base);
        let open = |b: &Path| Assets::open(b).context("opening the base folder");
        match (self, base) {
            (MapArg::File(_), Some(b)) => open(&b),
            (MapArg::File(_), None) => Ok(Assets::none()),
            (MapArg::Name(name), None) => bail!(
                "no base folder to look map `{name}` up in: pass --base DIR (the folder of .pk3 \
                 files), set SURFCACHE_BASE, or install the openarena packages"
            ),
            (MapArg::Name(name), Some(b)) => {
                let assets = open(&b)?;
                let names = assets.map_names();
                if !names.iter().any(|n| n.eq_ignore_ascii_case(name)) {
                    let listed = if names.is_empty() {
                        "it holds no maps/*.bsp".to_string()
                    } else {
                        let first: Vec<&str> = names.iter().take(8).map(String::as_str).collect();
                        format!(
                            "it holds {} maps: {}{}",
                            names.len(),
                            first.join(", "),
                            if names.len() > first.len() {
                                ", …"
                            } else {
                                ""
                            }
                        )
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_and_names_are_told_apart_and_bad_paths_say_what_was_given() {
        assert_eq!(
            MapArg::parse("oa_dm1").unwrap(),
            MapArg::Name("oa_dm1".into())
        );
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
}
