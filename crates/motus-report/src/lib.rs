//! Results of a motion prediction and everything made from them: the result file
//! (`result.json` + `trajectory.csv`), figures like those of Wang et al. (2005)
//! (joint angles, velocities and torques against time; stick-figure snapshots of the
//! motion), exports to other tools (CSV, OpenSim `.mot`, BVH), a self-contained
//! interactive HTML animation, and the comparison tables of the paper's Tables 4 and 5.
//!
//! * [`result`] — the result file schema ([`ResultFile`], [`Trajectory`]), reading and
//!   deterministic writing of a result directory as one unit;
//! * [`files`] — how every output is written ([`write_atomically`], [`write_file_set`])
//!   and checked beforehand;
//! * [`balance`] — ground reaction forces per contact, centres of pressure, centre of
//!   mass and the L5/S1 moment of a result ([`balance::add_balance`]);
//! * [`plot`] — SVG and PNG figures ([`plot_result`]);
//! * [`export`] — [`write_csv`], [`write_opensim_mot`], [`write_bvh`];
//! * [`animate`] — [`write_animation_html`];
//! * [`solved`] — [`result_file`], the result file of a solve;
//! * [`states`] — recorded motions as tables (the states CSV of `inverse-dynamics`);
//! * [`table`] — [`comparison_markdown`], [`comparison_csv`];
//! * [`compare_motion`] — a predicted motion against a measured OpenSim `.mot`
//!   ([`compare_motion::compare_motion`]): RMSE and r per mapped joint, overlaid curves.
//!
//! Library code never prints and never panics on bad input: every failure is a
//! [`ReportError`] naming the file concerned and what is wrong. Every file is written
//! atomically ([`write_atomically`]) and deterministically: the same input gives
//! byte-identical files.

pub mod animate;
pub mod balance;
pub mod compare_motion;
pub mod ergonomics;
pub mod export;
pub mod files;
mod kinematics;
pub mod measures;
pub mod plot;
pub mod result;
pub mod solved;
pub mod states;
pub mod table;

pub use animate::write_animation_html;
pub use export::{write_bvh, write_csv, write_opensim_mot};
pub use files::{check_writable_dir, check_writable_file, write_atomically, write_file_set};
pub use plot::plot_result;
pub use result::{
    read_result_dir, trajectory_csv, write_result_dir, ContactInfo, ObjectiveTermValue, ResultFile,
    Trajectory, RESULT_FILE, TRAJECTORY_FILE,
};
pub use solved::{outcome_message, result_file};
pub use table::{comparison_csv, comparison_markdown, ComparisonRow};

/// Something went wrong reading, checking or writing a file; `file` names it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReportError {
    /// The file could not be read or written (the operating system's reason).
    #[error("{file}: {message}")]
    Io { file: String, message: String },
    /// An output could not be written (the operating system's reason, a full disk
    /// included); `motus` exits with its own code for it.
    #[error("{file}: {message}")]
    Write { file: String, message: String },
    /// The file is not valid JSON or does not match the result schema.
    #[error("{file}: malformed result file: {message}")]
    Parse { file: String, message: String },
    /// The content is well-formed but inconsistent (array sizes, joint names, ...).
    #[error("{file}: {message}")]
    Invalid { file: String, message: String },
    /// A figure could not be drawn or encoded.
    #[error("{file}: cannot draw the figure: {message}")]
    Plot { file: String, message: String },
}

impl ReportError {
    /// The file the error is about.
    pub fn file(&self) -> &str {
        match self {
            ReportError::Io { file, .. }
            | ReportError::Write { file, .. }
            | ReportError::Parse { file, .. }
            | ReportError::Invalid { file, .. }
            | ReportError::Plot { file, .. } => file,
        }
    }

    pub(crate) fn invalid(file: &std::path::Path, message: impl Into<String>) -> Self {
        ReportError::Invalid {
            file: file.display().to_string(),
            message: message.into(),
        }
    }

    pub(crate) fn io(file: &std::path::Path, what: &str, err: &std::io::Error) -> Self {
        ReportError::Io {
            file: file.display().to_string(),
            message: format!("cannot {what}: {err}"),
        }
    }
}

/// Formats a number so that it reads back to the same `f64`: the shortest round-trip
/// decimal (`{}`), switching to exponent notation for very small or large magnitudes
/// so that no number is hundreds of digits long; `NaN`, `inf`, `-inf` otherwise.
pub(crate) fn fmt_f64(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".to_string()
    } else if a.is_finite() && !(1e-5..1e16).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// Quotes a CSV field when it needs it (RFC 4180).
pub(crate) fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
