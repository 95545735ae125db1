//! Refits `data/ansur2_regressions.toml` from the ANSUR II files:
//! `cargo run -p motus-population --example refit_ansur2 -- DIR` (or with
//! MOTUS_ANSUR2_DIR set), where DIR holds ansur2_male.csv and ansur2_female.csv.

use motus_population::ansur::{ansur2_dir, read_survey, Sex};
use motus_population::regression::Regressions;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let arg = std::env::args().nth(1).map(PathBuf::from);
    let dir = ansur2_dir(arg.as_deref())?;
    let table = Regressions::fit(
        &read_survey(&dir, Sex::Male)?,
        &read_survey(&dir, Sex::Female)?,
    )?;
    let out = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/ansur2_regressions.toml");
    std::fs::write(&out, table.to_toml())?;
    eprintln!("wrote {}", out.display());
    Ok(())
}
