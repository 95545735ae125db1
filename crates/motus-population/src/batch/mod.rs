//! Batch runs: a sweep of subjects x tasks x target grid ([`sweep`]), its cases and
//! warm-start trees ([`plan`]), the parallel, resumable run ([`run`]), the summary
//! table and the merge of shard runs ([`summary`]), and zone differentiation volumes
//! ([`zone`]).

pub mod plan;
pub mod run;
pub mod summary;
pub mod sweep;
pub mod zone;

pub use plan::{all_cases, clusters, Shard};
pub use run::{run_sweep, CaseRecord, Progress, RunReport};
pub use summary::{merge, summary, write_summary, Summary};
pub use sweep::{load_sweep, Sweep};

use crate::PopulationError;
use std::path::{Path, PathBuf};

/// After a run (or a merge): the summary of what `out` holds for `shard`'s cases, and,
/// when every case of the sweep is there, the zones. Returns the files written.
pub fn write_outputs(
    sweep: &Sweep,
    out: &Path,
    shard: Shard,
) -> Result<Vec<PathBuf>, PopulationError> {
    let mine: Vec<String> = {
        let cl = clusters(sweep);
        cl.into_iter()
            .enumerate()
            .filter(|(i, _)| shard.has(*i))
            .flat_map(|(_, c)| c.cases.into_iter().map(|x| x.id))
            .collect()
    };
    let (records, _) = summary::gather(&mine, &[out.to_path_buf()]);
    let mut files = write_summary(&records, out, &summary::summary_stem(shard))?;
    if shard.is_whole() && records.len() == mine.len() {
        files.extend(zone::write_zones(sweep, &records, out)?);
    }
    Ok(files)
}
