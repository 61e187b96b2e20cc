//! The output file of a recording, checked before a run starts: its folder exists, an existing file is
//! replaced only when asked, the file can be written ([`check`] without creating it, [`create`]).

use std::fmt;
use std::fs::{File, OpenOptions};
use std::path::Path;

/// Why a recording could not be written (one line, naming the path).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordError(pub String);

impl fmt::Display for RecordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for RecordError {}

/// Checks that [`create`] would succeed at `path` now, and leaves the file system as it was (an existing
/// file untouched, no new file left behind): what a runner made long before its run checks.
pub fn check(path: &Path, force: bool) -> Result<(), RecordError> {
    if path.exists() && force && !path.is_dir() {
        return OpenOptions::new()
            .write(true)
            .open(path)
            .map(drop)
            .map_err(|e| RecordError(format!("record: cannot write {}: {e}", path.display())));
    }
    create(path, force)?;
    std::fs::remove_file(path)
        .map_err(|e| RecordError(format!("record: cannot write {}: {e}", path.display())))
}

/// Creates the file at `path`: its folder must exist; an existing file is an error unless `force`.
pub fn create(path: &Path, force: bool) -> Result<File, RecordError> {
    let shown = path.display();
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(dir) = parent {
        if !dir.is_dir() {
            return Err(RecordError(format!(
                "record: the folder {} does not exist",
                dir.display()
            )));
        }
    }
    if path.is_dir() {
        return Err(RecordError(format!("record: {shown} is a folder")));
    }
    let mut o = OpenOptions::new();
    o.write(true);
    if force {
        o.create(true).truncate(true);
    } else {
        o.create_new(true);
    }
    o.open(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::AlreadyExists {
            RecordError(format!(
                "record: {shown} exists (force=True or --force replaces it)"
            ))
        } else {
            RecordError(format!("record: cannot write {shown}: {e}"))
        }
    })
}
