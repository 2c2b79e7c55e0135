//! A run's output set is atomic as a whole: its files are written into a fresh hidden directory
//! beside the target (`.NAME.tmpXXXXXX`) and the directory is renamed into place when complete,
//! replacing the previous set entirely. A lock (`.NAME.lock`, held with `flock` for the life of
//! the process, so a killed run releases it) refuses a second run writing the same directory.
//! Leftovers of a run that was killed are removed by the next run under the lock.

use std::fs::File;
use std::path::{Path, PathBuf};

use crate::Failure;

/// An output directory being written.
pub struct OutputSet {
    target: PathBuf,
    tmp: tempfile::TempDir,
    _lock: File,
}

fn other(what: &Path, e: std::io::Error) -> Failure {
    Failure::Other(format!("{}: {e}", what.display()))
}

impl OutputSet {
    /// Starts writing the set that will become `target`.
    pub fn begin(target: &Path) -> Result<Self, Failure> {
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| Failure::BadInput(format!("{}: not a directory name", target.display())))?;
        let parent = target.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent).map_err(|e| other(parent, e))?;
        if target.exists() && !target.is_dir() {
            return Err(Failure::BadInput(format!("{}: exists and is not a directory", target.display())));
        }
        let lock_path = parent.join(format!(".{name}.lock"));
        let lock = File::options()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(|e| other(&lock_path, e))?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(Failure::Other(format!(
                    "{}: another crane run is writing this directory (lock {})",
                    target.display(),
                    lock_path.display()
                )))
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(other(&lock_path, e)),
        }
        // Under the lock no other run uses our temporary names: remove what a killed run left.
        if let Ok(entries) = std::fs::read_dir(parent) {
            for e in entries.flatten() {
                let n = e.file_name().to_string_lossy().into_owned();
                if n.starts_with(&format!(".{name}.tmp")) || n.starts_with(&format!(".{name}.old")) {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
        let mut b = tempfile::Builder::new();
        let prefix = format!(".{name}.tmp");
        b.prefix(&prefix);
        #[cfg(unix)]
        b.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o777));
        let tmp = b.tempdir_in(parent).map_err(|e| other(parent, e))?;
        Ok(OutputSet { target: target.to_path_buf(), tmp, _lock: lock })
    }

    /// Where the files go while the set is written.
    pub fn path(&self) -> &Path {
        self.tmp.path()
    }

    /// Drops the set when Ctrl-C or SIGTERM came before it was complete: the target stays as it
    /// was.
    pub fn unless_interrupted(self) -> Result<Self, Failure> {
        if crate::interrupted() {
            return Err(Failure::Other(format!("interrupted: {} left as it was", self.target.display())));
        }
        Ok(self)
    }

    /// Moves the complete set into place, replacing the previous one whole.
    pub fn commit(self) -> Result<(), Failure> {
        let parent = self.target.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let name = self.target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let old = parent.join(format!(".{name}.old{}", std::process::id()));
        let had_old = self.target.exists();
        if had_old {
            std::fs::rename(&self.target, &old).map_err(|e| other(&self.target, e))?;
        }
        let tmp = self.tmp.keep();
        if let Err(e) = std::fs::rename(&tmp, &self.target) {
            // Put the previous set back; drop the new one.
            if had_old {
                let _ = std::fs::rename(&old, &self.target);
            }
            let _ = std::fs::remove_dir_all(&tmp);
            return Err(other(&self.target, e));
        }
        if had_old {
            let _ = std::fs::remove_dir_all(&old);
        }
        Ok(())
    }
}
