//! What the examples share.
#![allow(dead_code)]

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

/// Parses the command line into `T`: `--help` prints to stdout and exits 0; a bad command
/// line prints one line on stderr, `NAME: what is wrong`, and exits 2.
pub fn parse_args<T: clap::Parser>(name: &str) -> Result<T, std::process::ExitCode> {
    match T::try_parse() {
        Ok(args) => Ok(args),
        Err(e) => match e.kind() {
            clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion => {
                print!("{e}");
                Err(std::process::ExitCode::SUCCESS)
            }
            _ => {
                eprintln!("{name}: {}", one_line(&e));
                Err(std::process::ExitCode::from(2))
            }
        },
    }
}

/// clap's message on one line: its first paragraph (the missing arguments, say) without the
/// "error: " prefix, and without the usage block that follows.
fn one_line(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let paragraph: Vec<&str> = text
        .lines()
        .take_while(|l| !l.trim().is_empty())
        .map(str::trim)
        .collect();
    let joined = paragraph.join(" ");
    let message = joined.strip_prefix("error: ").unwrap_or(&joined);
    format!("{message} (--help lists the options)")
}

/// Parses a `--memory-limit` value: bytes, or a number with K, M, G or T (binary units).
pub fn memory_limit(v: &str) -> Result<cnn::MemoryLimit, String> {
    v.parse()
        .map_err(|e: cnn::ParseMemoryLimitError| e.to_string())
}

/// The most memory the process has held (its peak resident set), where the system tells
/// it (Linux's `/proc/self/status`), as `"peak memory 812.5 MiB"`; `None` elsewhere.
pub fn peak_memory() -> Option<String> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(format!("peak memory {}", cnn::show_bytes(kib * 1024)))
}
