//! Output files, the same way in every command.
//!
//! - Each output is opened (its folder created if missing) before the work
//!   starts, so that a path that cannot be written fails at once instead of
//!   after a long render or replay.
//! - Each is whole or absent: it is written to `NAME.partial` in the same
//!   folder and renamed to `NAME` only once complete ([`Pending::commit`];
//!   a rename within a folder is atomic). A run that fails removes its
//!   `.partial` files; one that is killed leaves them, which says that it did
//!   not finish, and nothing under a final name that it did not finish.
//!   A path that exists and is not a regular file (`/dev/stdout`, a pipe,
//!   `/dev/full`) is written in place: there is nothing to rename.
//! - `-` is stdout where the command writes one file of text.

use std::fs::{self, File};
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use surfcache_replay::{Request, write_trace};

/// Creates `dir` and its parents if missing.
pub fn create_dir(dir: &Path) -> Result<()> {
    fs::create_dir_all(dir).with_context(|| format!("creating folder {}", dir.display()))
}

/// The name an output is written under until it is complete.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    path.with_file_name(name)
}

/// An output file being written: under [`partial_path`] until
/// [`commit`](Pending::commit) renames it to its name; dropped uncommitted
/// (the command failed), it is removed.
pub struct Pending {
    file: BufWriter<File>,
    path: PathBuf,
    /// The `.partial` file, `None` where the path is written in place (not a
    /// regular file) or once committed.
    temp: Option<PathBuf>,
}

impl Pending {
    /// Creates the `.partial` file of `path` (truncating one an earlier,
    /// killed run left), creating its folder first.
    pub fn create(path: &Path) -> Result<Pending> {
        if let Some(parent) = path.parent()
            && !parent.as_os_str().is_empty()
        {
            create_dir(parent)?;
        }
        let in_place = fs::metadata(path).is_ok_and(|m| !m.is_file());
        let temp = (!in_place).then(|| partial_path(path));
        let file = File::create(temp.as_deref().unwrap_or(path))
            .with_context(|| format!("creating {}", path.display()))?;
        Ok(Pending {
            file: BufWriter::new(file),
            path: path.to_path_buf(),
            temp,
        })
    }

    /// The final name.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes the file and gives it its name (replacing a file of that
    /// name); an error names the file.
    pub fn commit(mut self) -> Result<()> {
        self.file
            .flush()
            .with_context(|| format!("writing {}", self.path.display()))?;
        if let Some(temp) = self.temp.take() {
            fs::rename(&temp, &self.path).with_context(|| {
                let _ = fs::remove_file(&temp);
                format!("renaming {} to {}", temp.display(), self.path.display())
            })?;
        }
        Ok(())
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        if let Some(temp) = self.temp.take() {
            let _ = fs::remove_file(temp);
        }
    }
}

impl Write for Pending {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file.write(buf)
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.file.write_all(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }
}

impl Seek for Pending {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.file.seek(pos)
    }
}

/// Removes `path` if it is a file (an earlier run's output that this run
/// replaces), so that a run that does not finish leaves nothing of that
/// name rather than a file of another run beside its own.
pub fn remove_stale(path: &Path) -> Result<()> {
    match fs::symlink_metadata(path) {
        Ok(m) if m.is_file() => {
            fs::remove_file(path).with_context(|| format!("removing {}", path.display()))
        }
        _ => Ok(()),
    }
}

/// Writes `img` as a PNG at `path`, whole or not at all.
pub fn write_png(path: &Path, img: &image::RgbImage) -> Result<()> {
    let mut out = Pending::create(path)?;
    img.write_to(&mut out, image::ImageFormat::Png)
        .with_context(|| format!("writing {}", path.display()))?;
    out.commit()
}

/// Stdout, locked, whose errors say that they are stdout's (`writing
/// stdout: No space left on device`) and keep their kind, so that a closed
/// pipe is still told apart (`main`'s `is_broken_pipe`). Every command
/// prints through it: nothing prints with `println!`, which panics.
pub fn stdout() -> Stdout {
    Stdout(io::stdout().lock())
}

/// See [`stdout`].
pub struct Stdout(io::StdoutLock<'static>);

fn named(e: io::Error) -> io::Error {
    io::Error::new(e.kind(), format!("writing stdout: {e}"))
}

impl Write for Stdout {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0.write(buf).map_err(named)
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.0.write_all(buf).map_err(named)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.0.flush().map_err(named)
    }
}

/// Where a command's one text output goes: a file, or stdout for `-`.
pub enum Output {
    /// `-`.
    Stdout(io::StdoutLock<'static>),
    /// A file, created before the work.
    File(Pending),
}

impl Output {
    /// Opens `path` for writing (`-`: stdout).
    pub fn open(path: &Path) -> Result<Output> {
        if path.as_os_str() == "-" {
            Ok(Output::Stdout(io::stdout().lock()))
        } else {
            Pending::create(path).map(Output::File)
        }
    }

    /// How to name it in messages.
    pub fn describe(path: &Path) -> String {
        if path.as_os_str() == "-" {
            "stdout".to_string()
        } else {
            path.display().to_string()
        }
    }

    /// Writes `requests` as a trace and flushes (a file: then gives it its
    /// name); an error names the output as [`describe`](Self::describe)
    /// does (`shown`).
    pub fn write_trace(mut self, shown: &str, requests: &[Request]) -> Result<()> {
        write_trace(&mut self, requests)
            .and_then(|()| self.flush())
            .with_context(|| format!("writing {shown}"))?;
        match self {
            Output::Stdout(_) => Ok(()),
            Output::File(f) => f.commit(),
        }
    }
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            Output::Stdout(w) => w.write(buf),
            Output::File(w) => w.write(buf),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        match self {
            Output::Stdout(w) => w.flush(),
            Output::File(w) => w.flush(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("surfcache-output-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_file_has_its_name_only_once_committed() {
        let dir = scratch("commit");
        let path = dir.join("a.csv");
        fs::write(&path, "old").unwrap();
        let mut f = Pending::create(&path).unwrap();
        f.write_all(b"new, ").unwrap();
        f.flush().unwrap();
        // The old file is untouched while the new one is written.
        assert_eq!(fs::read_to_string(&path).unwrap(), "old");
        assert_eq!(fs::read_to_string(partial_path(&path)).unwrap(), "new, ");
        f.write_all(b"whole").unwrap();
        f.commit().unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "new, whole");
        assert!(!partial_path(&path).exists());
        fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_file_dropped_uncommitted_leaves_nothing() {
        let dir = scratch("drop");
        let path = dir.join("sub/b.png");
        let mut f = Pending::create(&path).unwrap();
        f.write_all(b"half").unwrap();
        drop(f);
        assert!(!path.exists());
        assert!(!partial_path(&path).exists());
        fs::remove_dir_all(dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn a_device_is_written_in_place() {
        // Nothing is created beside /dev/null, and it stays a device.
        let mut f = Pending::create(Path::new("/dev/null")).unwrap();
        f.write_all(b"gone").unwrap();
        f.commit().unwrap();
        assert!(!Path::new("/dev/null.partial").exists());
        assert!(!fs::metadata("/dev/null").unwrap().is_file());
    }
}
