//! Output files that appear whole or not at all.
//!
//! Every file fdi writes goes to a temporary file in the destination's folder and is renamed
//! over the destination only once it is complete and flushed. A run that fails or is killed
//! half-way leaves no partial file (the temporary file is removed when dropped).

use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Temporary files being written, so that an interrupted program can remove them.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Registers a temporary file under way (see [`remove_pending`]).
pub fn track(path: &Path) {
    if let Ok(mut p) = PENDING.lock() {
        p.push(path.to_owned());
    }
}

/// Forgets a temporary file (renamed into place, or already removed).
pub fn untrack(path: &Path) {
    if let Ok(mut p) = PENDING.lock() {
        p.retain(|q| q != path);
    }
}

/// Removes every temporary file under way. A program calls this from its interrupt
/// (Ctrl-C, SIGTERM) handler before it exits, so that an interrupted run leaves nothing
/// behind: the destination is never written until complete, and the temporary file goes.
pub fn remove_pending() {
    if let Ok(mut p) = PENDING.lock() {
        for path in p.drain(..) {
            let _ = std::fs::remove_file(path);
        }
    }
}

/// Writes `path` by calling `fill` on a buffered writer to a temporary file beside it, then
/// renaming it into place. If `fill` fails, nothing is left behind.
pub fn write_with<E>(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> Result<(), E>,
) -> Result<(), E>
where
    E: From<io::Error>,
{
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".fdi-").suffix(".tmp");
    // A temporary file is private (0600) by default; an output file is an ordinary file
    // (0666 less the umask, as any program's output).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let tmp = builder.tempfile_in(dir)?;
    let tmp_path = tmp.path().to_owned();
    track(&tmp_path);
    let result = (|| {
        let mut w = BufWriter::new(tmp);
        fill(&mut w)?;
        w.flush()?;
        let tmp = w.into_inner().map_err(|e| e.into_error())?;
        tmp.as_file().sync_all()?;
        tmp.persist(path).map_err(|e| e.error)?;
        Ok(())
    })();
    untrack(&tmp_path);
    result
}

/// Writes a string to `path` atomically.
pub fn write_string(path: &Path, text: &str) -> io::Result<()> {
    write_with(path, |w| w.write_all(text.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_fill_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        let r: io::Result<()> = write_with(&path, |w| {
            w.write_all(b"half")?;
            Err(io::Error::other("stop"))
        });
        assert!(r.is_err());
        assert!(!path.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        write_string(&path, "whole").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "whole");
    }
}
