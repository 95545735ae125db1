//! The command line's arguments (clap): the subcommands and the method settings that
//! take the place of a task file's.

use clap::{Args, Parser, Subcommand, ValueEnum};
use motus_ocp::task::{Continuation, MethodOverrides};
use motus_ocp::{DiscretizationKind, Formulation};
use motus_solve::{Backend, HessianMode, LinearSolver};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "motus",
    version,
    about = "Predict human and robot motion by optimal control (Wang et al. 2005)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Solve a task file and write DIR/result.json and DIR/trajectory.csv.
    Solve {
        task: PathBuf,
        #[command(flatten)]
        method: MethodArgs,
        /// Output directory.
        #[arg(long, short, default_value = "out")]
        output: PathBuf,
        /// Start from the solution in this result directory (any method and mesh).
        #[arg(long)]
        guess: Option<PathBuf>,
        /// No progress lines on stderr.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Solve with every formulation x discretization pair and print the paper's table.
    Compare {
        task: PathBuf,
        #[arg(long)]
        intervals: Option<usize>,
        #[arg(long)]
        control_points: Option<usize>,
        /// Wall-clock limit of each pair's solve, s (a pair that hits it is reported
        /// with status max_time).
        #[arg(long)]
        time_limit: Option<f64>,
        /// CSV file for the table.
        #[arg(long, default_value = "out/compare.csv")]
        csv: PathBuf,
    },
    /// Compare the exact Jacobian and Hessian with finite differences at the initial guess.
    Check {
        task: PathBuf,
        #[command(flatten)]
        method: MethodArgs,
    },
    /// Joint torques of a recorded motion by inverse dynamics (eq. 7).
    InverseDynamics {
        /// Model file or built-in model name.
        #[arg(long)]
        model: String,
        /// CSV with a header: time, then q_<joint>..., qd_<joint>..., qdd_<joint>... .
        #[arg(long)]
        states: PathBuf,
        /// Output CSV (time, tau_<joint>...); stdout when omitted.
        #[arg(long)]
        output: Option<PathBuf>,
    },
    /// Summary and validity report of a model file or built-in model.
    Model { model: String },
    /// SVG and PNG figures of a result: joint angles, velocities, torques, stick figures;
    /// on the ground also the ground reaction forces and the centre of pressure (top view).
    Plot {
        result_dir: PathBuf,
        /// Output directory (default: the result directory).
        #[arg(long)]
        output: Option<PathBuf>,
    },
    /// A self-contained HTML page that plays the motion in 3-D.
    Animate {
        result_dir: PathBuf,
        #[arg(long)]
        output: Option<PathBuf>,
    },
    /// A subject model: segment lengths from ANSUR II, masses from de Leva (1996).
    Subject(SubjectArgs),
    /// Ergonomic measures of a result: joint torques against strength, the L5/S1
    /// moment and, for a lifting task, the revised NIOSH lifting equation.
    Ergonomics {
        result_dir: PathBuf,
        /// The task file (default: the one the result names).
        #[arg(long)]
        task: Option<PathBuf>,
        /// JSON file to write (default: RESULT_DIR/ergonomics.json).
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Run a sweep of subjects x tasks x targets in parallel (resumable, shardable),
    /// or merge shard outputs.
    Batch(BatchArgs),
    /// Export a result as BVH, OpenSim .mot or CSV.
    Export {
        result_dir: PathBuf,
        #[arg(long, value_enum)]
        format: ExportFormat,
        #[arg(long)]
        output: Option<PathBuf>,
        /// Frames per second of the BVH.
        #[arg(long, default_value_t = 60.0)]
        fps: f64,
    },
    /// Compare a predicted motion with a measured OpenSim motion (.mot): RMSE and r per
    /// mapped joint, as a table, a CSV file and overlaid curves.
    CompareMotion {
        result_dir: PathBuf,
        /// OpenSim storage file (a "Coordinates" .mot, e.g. inverse kinematics).
        measured: PathBuf,
        /// OpenSim-to-motus mapping (default: the one shipped with the result's built-in model).
        #[arg(long)]
        mapping: Option<PathBuf>,
        /// CSV of the table (default: RESULT_DIR/compare_motion.csv).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// SVG of the overlaid joint curves (default: RESULT_DIR/compare_motion.svg).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Start of the measured window, s (default: the file's first frame).
        #[arg(long = "from", allow_negative_numbers = true)]
        from: Option<f64>,
        /// End of the measured window, s (default: the file's last frame).
        #[arg(long = "to", allow_negative_numbers = true)]
        to: Option<f64>,
    },
}

/// `motus subject`.
#[derive(Args)]
pub struct SubjectArgs {
    /// male or female.
    #[arg(long)]
    pub sex: Option<String>,
    /// Stature, m.
    #[arg(long)]
    pub stature: Option<f64>,
    /// Body mass, kg.
    #[arg(long)]
    pub mass: Option<f64>,
    /// Percentile (1-99) of the sex's ANSUR II stature.
    #[arg(long)]
    pub stature_percentile: Option<f64>,
    /// Percentile (1-99) of the sex's ANSUR II body mass.
    #[arg(long)]
    pub mass_percentile: Option<f64>,
    /// A surveyed ANSUR II subject (`subjectid`), with their own dimensions.
    #[arg(long)]
    pub ansur_id: Option<u64>,
    /// The ANSUR II folder (default: $MOTUS_ANSUR2_DIR); only for --ansur-id.
    #[arg(long)]
    pub ansur2: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "upper-body")]
    pub body: motus_population::Body,
    /// The model file to write.
    #[arg(long, short, default_value = "subject.toml")]
    pub output: PathBuf,
}

/// `motus batch`.
#[derive(Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct BatchArgs {
    #[command(subcommand)]
    pub command: Option<BatchCommand>,
    /// The sweep file (subjects x tasks x targets; see docs/batch.md).
    pub sweep: Option<PathBuf>,
    /// Output folder: cases/, subjects/, summary.csv, summary.parquet, zone/.
    #[arg(long, short, default_value = "batch")]
    pub output: PathBuf,
    /// Run shard I of N (0-based); default from SLURM_ARRAY_TASK_ID or
    /// JOB_COMPLETION_INDEX when set, else the whole sweep.
    #[arg(long)]
    pub shard: Option<String>,
    /// Threads (default: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// The ANSUR II folder (default: $MOTUS_ANSUR2_DIR).
    #[arg(long)]
    pub ansur2: Option<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Subcommand)]
pub enum BatchCommand {
    /// Join shard outputs into the summary a single run writes.
    Merge {
        sweep: PathBuf,
        /// The shards' output folders (default: --output, when they shared it).
        dirs: Vec<PathBuf>,
        #[arg(long, short, default_value = "batch")]
        output: PathBuf,
        #[arg(long)]
        ansur2: Option<PathBuf>,
    },
}

#[derive(Clone, Copy, ValueEnum)]
pub enum ExportFormat {
    Bvh,
    Mot,
    Csv,
}

/// Method settings in place of the task file's (see `MethodOverrides`).
#[derive(Args, Clone, Default)]
pub struct MethodArgs {
    #[arg(long, value_enum)]
    pub formulation: Option<Formulation>,
    #[arg(long, value_enum)]
    pub discretization: Option<DiscretizationKind>,
    #[arg(long)]
    pub intervals: Option<usize>,
    #[arg(long)]
    pub control_points: Option<usize>,
    #[arg(long)]
    pub max_iterations: Option<usize>,
    /// Wall-clock limit of the solve, s.
    #[arg(long)]
    pub time_limit: Option<f64>,
    #[arg(long, value_enum)]
    pub hessian: Option<HessianMode>,
    /// KKT factor: `auto` (condensed dense where it pays) or `sparse`.
    #[arg(long, value_enum)]
    pub linear_solver: Option<LinearSolver>,
    /// NLP solver: `auto` (the compact interior-point method where it fits,
    /// pounce otherwise and as its fallback), `ipm` or `pounce`.
    #[arg(long, value_enum)]
    pub solver: Option<Backend>,
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// Coarser interval counts solved first, e.g. `10,20`; `auto` (the default: for central
    /// differences from N = 200 on, N = 50 and then tenfold refinements) or `none`.
    #[arg(long)]
    pub continuation: Option<String>,
}

impl MethodArgs {
    /// The overrides these flags set; a malformed `--continuation` says why.
    pub fn overrides(&self) -> Result<MethodOverrides, String> {
        let continuation = match &self.continuation {
            Some(list) => {
                Some(parse_continuation(list).map_err(|e| format!("--continuation {list}: {e}"))?)
            }
            None => None,
        };
        Ok(MethodOverrides {
            formulation: self.formulation,
            discretization: self.discretization,
            intervals: self.intervals,
            control_points: self.control_points,
            max_iterations: self.max_iterations,
            time_limit: self.time_limit,
            hessian: self.hessian,
            linear_solver: self.linear_solver,
            solver: self.solver,
            tolerance: self.tolerance,
            continuation,
        })
    }

    /// How the command line wrote the setting of task-file key `key` (under
    /// `method`), if it set it.
    pub fn flag(&self, key: &str) -> Option<String> {
        let value = |v: Option<String>| v.map(|v| format!("--{} {v}", key.replace('_', "-")));
        let name = |v: Option<&dyn ValueEnumName>| v.map(|v| v.name());
        match key {
            "formulation" => value(name(self.formulation.as_ref().map(|v| v as _))),
            "discretization" => value(name(self.discretization.as_ref().map(|v| v as _))),
            "intervals" => value(self.intervals.map(|v| v.to_string())),
            "control_points" => value(self.control_points.map(|v| v.to_string())),
            "max_iterations" => value(self.max_iterations.map(|v| v.to_string())),
            "time_limit" => value(self.time_limit.map(|v| v.to_string())),
            "hessian" => value(name(self.hessian.as_ref().map(|v| v as _))),
            "linear_solver" => value(name(self.linear_solver.as_ref().map(|v| v as _))),
            "solver" => value(name(self.solver.as_ref().map(|v| v as _))),
            "tolerance" => value(self.tolerance.map(|v| v.to_string())),
            "continuation" => value(self.continuation.clone()),
            _ => None,
        }
    }
}

/// The command-line name of a value of a `ValueEnum`.
trait ValueEnumName {
    fn name(&self) -> String;
}

impl<T: ValueEnum> ValueEnumName for T {
    fn name(&self) -> String {
        self.to_possible_value()
            .map_or(String::new(), |v| v.get_name().to_string())
    }
}

/// `10,20` -> [10, 20]; `none` -> []; `auto`.
pub fn parse_continuation(list: &str) -> Result<Continuation, String> {
    if let Ok(word) = Continuation::from_word(list.trim()) {
        return Ok(word);
    }
    list.split(',')
        .map(|v| {
            v.trim().parse::<usize>().map_err(|_| {
                format!(
                    "`{}` is not a number of intervals (give e.g. 10,20, auto or none)",
                    v.trim()
                )
            })
        })
        .collect::<Result<Vec<usize>, String>>()
        .map(Continuation::Meshes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn continuation_lists_parse_and_bad_ones_say_why() {
        assert_eq!(
            parse_continuation("10, 20"),
            Ok(Continuation::Meshes(vec![10, 20]))
        );
        assert_eq!(parse_continuation("none"), Ok(Continuation::Meshes(vec![])));
        assert_eq!(parse_continuation("auto"), Ok(Continuation::Auto));
        let e = parse_continuation("10,x").unwrap_err();
        assert!(e.contains("`x` is not a number of intervals"), "{e}");
    }
}
