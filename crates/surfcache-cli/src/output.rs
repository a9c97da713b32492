//! Output files, the same way in every command: each output is opened (its
//! folder created if missing) before the work starts, so that a path that
//! cannot be written fails at once instead of after a long render or replay;
//! `-` is stdout where the command writes one file of text.

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::Path;

use anyhow::{Context, Result};
use surfcache_replay::{Request, write_trace};

/// Creates `dir` and its parents if missing.
pub fn create_dir(dir: &Path) -> Result<()> {
    fs::create_dir_all(dir).with_context(|| format!("creating folder {}", dir.display()))
}

/// Creates (or truncates) the file at `path`, creating its folder first.
pub fn create(path: &Path) -> Result<BufWriter<File>> {
    if let Some(parent) = path.parent()
        && !parent.as_os_str().is_empty()
    {
        create_dir(parent)?;
    }
    let file = File::create(path).with_context(|| format!("creating {}", path.display()))?;
    Ok(BufWriter::new(file))
}

/// Where a command's one text output goes: a file, or stdout for `-`.
pub enum Output {
    /// `-`.
    Stdout(io::StdoutLock<'static>),
    /// A file, created before the work.
    File(BufWriter<File>),
}

impl Output {
    /// Opens `path` for writing (`-`: stdout).
    pub fn open(path: &Path) -> Result<Output> {
        if path.as_os_str() == "-" {
            Ok(Output::Stdout(io::stdout().lock()))
        } else {
            create(path).map(Output::File)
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

    /// Writes `requests` as a trace and flushes; an error names the
    /// output as [`describe`](Self::describe) does (`shown`).
    pub fn write_trace(mut self, shown: &str, requests: &[Request]) -> Result<()> {
        write_trace(&mut self, requests)
            .and_then(|()| self.flush())
            .with_context(|| format!("writing {shown}"))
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
