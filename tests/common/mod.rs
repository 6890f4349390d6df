//! What the example tests share: the example binary that `cargo test` builds beside them,
//! and the checks of a refused run.
#![allow(dead_code)]

use std::process::{Command, Output};

/// The example `name`: target/<profile>/deps/TEST-HASH → target/<profile>/examples/NAME.
pub fn example(name: &str) -> Command {
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().unwrap().parent().unwrap();
    let bin = dir
        .join("examples")
        .join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.exists(),
        "{} is missing: cargo test builds the examples",
        bin.display()
    );
    Command::new(bin)
}

/// Bytes as text, invalid UTF-8 replaced.
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A refused run: exit code 2, one line on stderr that says `says`, no panic.
pub fn refused(out: &Output, says: &str) {
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(err.contains(says), "{err:?} should say {says:?}");
    assert!(!err.contains("panicked"), "{err}");
}
