//! The ANSUR II folder for tests: `$MOTUS_ANSUR2_DIR`, else `shared/data/ansur2` beside
//! the workspace (where the project keeps it).

#![allow(dead_code)]

use std::path::PathBuf;

pub fn ansur2_dir() -> PathBuf {
    if let Some(v) = std::env::var_os("MOTUS_ANSUR2_DIR") {
        return PathBuf::from(v);
    }
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/ansur2");
    assert!(
        dir.join("ansur2_male.csv").is_file(),
        "the ANSUR II files are not at {}: set MOTUS_ANSUR2_DIR to their folder",
        dir.display()
    );
    dir
}
