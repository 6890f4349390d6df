//! What the examples share.

use std::path::PathBuf;

/// Checks, before a run, that each output path given can be written into: its folder exists
/// and the path is not a folder itself. A long run then never ends in a write error.
///
/// # Errors
/// One line naming the flag and the path.
pub fn check_outputs(outputs: &[(&str, &Option<PathBuf>)]) -> Result<(), String> {
    for &(flag, path) in outputs {
        if let Some(path) = path {
            let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
            if dir.is_some_and(|d| !d.is_dir()) || path.is_dir() {
                return Err(format!(
                    "{flag} {}: no such directory to write into",
                    path.display()
                ));
            }
        }
    }
    Ok(())
}
