//! Populations: subject models from the ANSUR II survey and de Leva's (1996) segment
//! tables ([`subject`]), and batch runs of tasks over subjects and target grids that
//! run in parallel, resume, and shard across a cluster ([`batch`]).
//!
//! * [`ansur`]: the survey's files and the body measures a model needs;
//! * [`regression`]: the measures' regressions on stature and mass (shipped fit);
//! * [`segments`]: which lengths of each built-in body model a measure sets;
//! * [`subject`]: the model of a person;
//! * [`batch`]: sweeps, their parallel and sharded runs, summary tables and zones.

pub mod ansur;
pub mod batch;
pub mod regression;
pub mod segments;
pub mod subject;

pub use ansur::Sex;
pub use subject::{subject_model, Body, Person, SubjectModel};

/// Input or data that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PopulationError {
    /// A value given by the user: the key and what is wrong.
    #[error("`{key}`: {message}")]
    Invalid { key: String, message: String },
    /// The survey's files (the message names the file).
    #[error("{0}")]
    Data(String),
    #[error(transparent)]
    Model(#[from] motus_model::ModelError),
}
