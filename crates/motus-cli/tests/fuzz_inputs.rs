//! Mutation fuzzing of the input files: the shipped examples (`examples/arm/*.toml`,
//! `models/*.toml`) with lines deleted or duplicated, numbers replaced by random, huge,
//! negative, NaN or infinite values, tokens swapped, the text truncated, characters
//! flipped and plausible lines inserted. Every mutant goes through the loaders and, when
//! it loads, the model's dynamics, the transcription and a 5-iteration solve; none may
//! panic (a panic caught inside the solver backend counts too). The input either loads
//! or gets an error, nothing else.
//!
//! Deterministic: a fixed seed and a small self-contained generator. `MOTUS_FUZZ_SEED`,
//! `MOTUS_FUZZ_CASES` (loader cases) and `MOTUS_FUZZ_SOLVES` run other or more cases;
//! `MOTUS_FUZZ_VERBOSE=1` prints the counts.

use motus_model::dynamics::{cholesky_solve, forward_dynamics, inverse_dynamics, mass_matrix};
use motus_model::file::{build_model, parse_model_spec};
use motus_model::{Data, Model};
use motus_ocp::task::{Method, MethodOverrides, Task};
use motus_ocp::{DiscretizationKind, Formulation};
use motus_solve::{PounceSolver, SolverOptions};
use std::cell::RefCell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

/// SplitMix64: tiny, fast and the same everywhere.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

fn read(path: &str) -> (String, String) {
    let text = std::fs::read_to_string(repo(path)).unwrap_or_else(|e| panic!("{path}: {e}"));
    (path.to_string(), text)
}

struct Sources {
    tasks: Vec<(String, String)>,
    arm: (String, String),
    models: Vec<(String, String)>,
}

fn sources() -> Sources {
    Sources {
        tasks: ["case1", "case2", "case3", "case3r"]
            .iter()
            .map(|c| read(&format!("examples/arm/{c}.toml")))
            .collect(),
        arm: read("models/two_link_arm.toml"),
        models: vec![
            read("models/two_link_arm.toml"),
            read("models/upper_body.toml"),
        ],
    }
}

/// Byte ranges of the numbers in `text` (with a leading minus sign).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'));
        if !starts {
            i += 1;
            continue;
        }
        let start = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
        let mut j = i;
        while j < b.len()
            && (b[j].is_ascii_digit()
                || b[j] == b'.'
                || b[j] == b'_'
                || ((b[j] == b'e' || b[j] == b'E') && j > i)
                || ((b[j] == b'-' || b[j] == b'+') && (b[j - 1] == b'e' || b[j - 1] == b'E')))
        {
            j += 1;
        }
        out.push((start, j));
        i = j;
    }
    out
}

fn random_number(rng: &mut Rng) -> String {
    match rng.below(12) {
        0 => "nan".into(),
        1 => rng.pick(&["inf", "-inf", "+inf"]).to_string(),
        2 => rng
            .pick(&["1e308", "-1e308", "1e300", "1.7976931348623157e308"])
            .to_string(),
        3 => rng
            .pick(&["1e-300", "5e-324", "-1e-12", "0.0", "-0.0"])
            .to_string(),
        4 => rng.pick(&["0", "1", "2", "3", "4", "-1", "-2"]).to_string(),
        5 => rng
            .pick(&["99999999999999999999", "-9223372036854775808", "100001"])
            .to_string(),
        6 => format!("{}", rng.below(200)),
        7 => format!("-{:.3}", 10.0 * rng.unit()),
        8 => format!(
            "{:e}",
            (rng.unit() - 0.5) * 10f64.powi(rng.below(40) as i32 - 20)
        ),
        _ => format!("{:.4}", 4.0 * (rng.unit() - 0.5)),
    }
}

/// Lines that are valid somewhere in a task or model file, inserted anywhere.
const LINES: &[&str] = &[
    "intervals = 3",
    "intervals = 7",
    "control_points = 4",
    "control_points = 5",
    "shooting_substeps = 1",
    "duration = 0.5",
    "guess = 0.3",
    "formulation = \"sve\"",
    "formulation = \"dc\"",
    "discretization = \"hermite\"",
    "discretization = \"bspline\"",
    "discretization = \"chebyshev\"",
    "hessian = \"exact\"",
    "hessian = \"lbfgs\"",
    "tolerance = 1e-3",
    "time_limit = 0.5",
    "max_iterations = 2",
    "[method]",
    "[final]",
    "[initial]",
    "[constraints]",
    "velocity_limits = false",
    "torque_limits = false",
    "joint_limits = false",
    "acceleration_limit = 5.0",
    "[[constraints.joint_bounds]]\njoint = \"elbow\"\nlower = -2.5\nupper = 0.5",
    "[[constraints.joint_bounds]]\njoint = \"shoulder\"\nupper = 0.2",
    "[[constraints.point_bounds]]\npoint = \"hand\"\naxis = \"y\"\nlower = -0.1",
    "[[final.points]]\npoint = \"hand\"\nposition = [0.3, 0.4, 0.0]",
    "[[loads]]\nlink = \"elbow\"\nforce = [0.0, 1.0, 0.0]",
    "[[objective]]\nterm = \"effort\"\nnormalized = true",
    "[[objective]]\nterm = \"discomfort\"",
    "[[objective]]\nterm = \"joint_displacement\"\njoint_weights = [1.0, 2.0]",
    "[[objective]]\nterm = \"delta_potential_energy\"",
    "[[objective]]\nterm = \"line_tracking\"\npoint = \"hand\"",
    "[[objective]]\nterm = \"time\"\nweight = 0.0",
    "stature = 1.8\nbody_mass = 80.0",
    "limits = [-1.0, 1.0]",
    "velocity_limit = 2.0",
    "stiffness = 3.0",
    "q_natural = 0.5",
    "type = \"prismatic\"",
    "d0 = 0.1",
    "alpha = 1.5707963",
    "gravity = [0.0, -9.81, 0.0]",
    "reference_stature = 1.7\nreference_mass = 70.0",
    "[[points]]\nname = \"tip\"\nlink = \"shoulder\"\nposition = [0.1, 0.0, 0.0]",
    "self_collision = [[\"shoulder\", \"elbow\"]]",
    "shapes = [{ type = \"sphere\", center = [0.0, 0.0, 0.0], radius = 0.05 }]",
    "link = { mass = 1.0, inertia = [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]] }",
    "bogus = 1",
];

/// One random mutation of `text`, described for the failure report.
fn mutate(rng: &mut Rng, text: &str) -> (String, String) {
    let mut lines: Vec<&str> = text.lines().collect();
    if lines.is_empty() {
        lines.push("");
    }
    let line = rng.below(lines.len());
    let joined = |v: Vec<&str>| v.join("\n") + "\n";
    match rng.below(10) {
        0 => {
            let mut v = lines.clone();
            v.remove(line);
            (joined(v), format!("delete line {}", line + 1))
        }
        1 => {
            let mut v = lines.clone();
            v.insert(line, lines[line]);
            (joined(v), format!("duplicate line {}", line + 1))
        }
        2..=4 => {
            let nums = numbers(text);
            if nums.is_empty() {
                return (text.to_string(), "no number to replace".into());
            }
            let (a, b) = *rng.pick(&nums);
            let new = random_number(rng);
            let what = format!("replace {} at byte {a} by {new}", &text[a..b]);
            (format!("{}{new}{}", &text[..a], &text[b..]), what)
        }
        5 => {
            let mut tokens: Vec<&str> = text.split(' ').collect();
            let (i, j) = (rng.below(tokens.len()), rng.below(tokens.len()));
            tokens.swap(i, j);
            (
                tokens.join(" "),
                format!("swap space-separated tokens {i} and {j}"),
            )
        }
        6 => {
            let chars: Vec<char> = text.chars().collect();
            let at = rng.below(chars.len() + 1);
            (
                chars[..at].iter().collect(),
                format!("truncate at char {at}"),
            )
        }
        7 => {
            let mut chars: Vec<char> = text.chars().collect();
            if chars.is_empty() {
                return (String::new(), "empty".into());
            }
            let at = rng.below(chars.len());
            let c = if rng.below(3) == 0 {
                char::from(32 + rng.below(95) as u8)
            } else {
                *rng.pick(&[
                    '[', ']', '{', '}', '=', '"', ',', '.', '#', '\n', '-', '0', 'e', ' ',
                ])
            };
            chars[at] = c;
            (chars.into_iter().collect(), format!("char {at} := {c:?}"))
        }
        _ => {
            let new = *rng.pick(LINES);
            let mut v = lines.clone();
            v.insert(line, new);
            (
                joined(v),
                format!("insert {new:?} before line {}", line + 1),
            )
        }
    }
}

fn mutate_some(rng: &mut Rng, text: &str) -> (String, Vec<String>) {
    let mut text = text.to_string();
    let mut what = Vec::new();
    for _ in 0..1 + rng.below(3) {
        let (t, w) = mutate(rng, &text);
        text = t;
        what.push(w);
    }
    (text, what)
}

thread_local! {
    /// Panics seen on this thread inside [`guarded`], even those caught further down
    /// (the solver backend turns a panic into a `Failed` status).
    static PANICS: RefCell<Option<Vec<String>>> = const { RefCell::new(None) };
}

fn install_panic_recorder() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let recorded = PANICS.with(|p| match p.borrow_mut().as_mut() {
                Some(v) => {
                    let bt = std::backtrace::Backtrace::force_capture();
                    v.push(format!("{info}\n{bt}"));
                    true
                }
                None => false,
            });
            if !recorded {
                default(info);
            }
        }));
    });
}

/// Runs `f`, returning its value (`None` if it panicked) and every panic recorded on
/// the way, silently.
fn guarded<T>(f: impl FnOnce() -> T) -> (Option<T>, Vec<String>) {
    PANICS.with(|p| *p.borrow_mut() = Some(Vec::new()));
    let out = catch_unwind(AssertUnwindSafe(f)).ok();
    let panics = PANICS.with(|p| p.borrow_mut().take()).unwrap_or_default();
    (out, panics)
}

/// What one mutant reached.
#[derive(Default, Debug)]
struct Counts {
    cases: usize,
    loaded: usize,
    transcribed: usize,
    solved: usize,
}

/// The model checks of `motus model`, plus one forward and inverse dynamics call.
fn exercise_model(model: &Model) {
    let n = model.dof();
    let mut data = Data::<f64>::new(model);
    let q = model.q_natural();
    let mut m = mass_matrix(model, &mut data, &q).to_vec();
    let mut rhs = vec![1.0; n];
    let _ = cholesky_solve(&mut m, n, &mut rhs);
    let qd = vec![0.1; n];
    let qdd = vec![-0.2; n];
    let tau = inverse_dynamics(model, &mut data, &q, &qd, &qdd, &[]).to_vec();
    let _ = forward_dynamics(model, &mut data, &q, &qd, &tau, &[]);
}

/// A mutant: an optional mutated model file (written as `arm.toml` next to the task,
/// which then refers to it) and a task or model text.
struct Case {
    task: Option<String>,
    model: Option<String>,
    model_is_upper_body: bool,
    what: Vec<String>,
}

fn generate(rng: &mut Rng, src: &Sources) -> Case {
    let mut what = Vec::new();
    match rng.below(3) {
        0 => {
            let (name, text) = rng.pick(&src.models);
            let (t, w) = mutate_some(rng, text);
            what.push(format!("model {name}: {}", w.join("; ")));
            Case {
                task: None,
                model_is_upper_body: name.contains("upper_body"),
                model: Some(t),
                what,
            }
        }
        k => {
            let (name, text) = rng.pick(&src.tasks);
            let mut model = None;
            let mut task = text.clone();
            if k == 2 {
                let (t, w) = mutate_some(rng, &src.arm.1);
                what.push(format!("model {} as arm.toml: {}", src.arm.0, w.join("; ")));
                model = Some(t);
                task = task.replace("model = \"two_link_arm\"", "model = \"arm.toml\"");
            }
            let mutate_task = k == 1 || rng.below(2) == 0;
            if mutate_task {
                let (t, w) = mutate_some(rng, &task);
                what.push(format!("task {name}: {}", w.join("; ")));
                task = t;
            } else {
                what.push(format!("task {name} as is"));
            }
            Case {
                task: Some(task),
                model,
                model_is_upper_body: false,
                what,
            }
        }
    }
}

/// Loads a case: `Ok(None)` for a model-only case that loaded, `Ok(Some(problem))` for
/// a task that loaded, `Err` for an input error (the expected outcome of most mutants).
fn load(case: &Case, dir: &Path) -> Result<Option<Task>, String> {
    if let Some(m) = &case.model {
        std::fs::write(dir.join("arm.toml"), m).unwrap();
    }
    match &case.task {
        None => {
            let file = if case.model_is_upper_body {
                "upper_body.toml"
            } else {
                "arm.toml"
            };
            let spec = parse_model_spec(case.model.as_deref().unwrap(), false, file)
                .map_err(|e| e.to_string())?;
            let model = build_model(&spec, file).map_err(|e| e.to_string())?;
            exercise_model(&model);
            Ok(None)
        }
        Some(text) => {
            let p = Task::from_toml(text, "task.toml", dir, &MethodOverrides::default())
                .map_err(|e| e.to_string())?;
            exercise_model(&p.problem.model);
            Ok(Some(p))
        }
    }
}

/// Keeps the mutants fast: a huge N is valid input but makes a slow test.
fn bound_size(p: &mut Task, max_intervals: usize, rng: &mut Rng) {
    if p.method.intervals() > max_intervals {
        p.method = p.method.with_intervals(1 + rng.below(max_intervals));
    }
    if let Method::Shooting { substeps, .. } = &mut p.method {
        *substeps = (*substeps).min(8);
    }
}

fn report(kind: &str, case: &Case, panics: &[String]) -> String {
    format!(
        "{kind} panicked for the mutant [{}]\n--- task ---\n{}\n--- model (arm.toml) ---\n{}\n--- panic ---\n{}",
        case.what.join(" | "),
        case.task.as_deref().unwrap_or("(none: a model-only case)"),
        case.model.as_deref().unwrap_or("(the built-in)"),
        panics.join("\n")
    )
}

fn verbose() -> bool {
    std::env::var_os("MOTUS_FUZZ_VERBOSE").is_some()
}

#[test]
fn mutated_input_files_never_panic_the_loaders() {
    install_panic_recorder();
    let src = sources();
    let dir = tempfile::tempdir().unwrap();
    let seed = env_usize("MOTUS_FUZZ_SEED", 20050101) as u64;
    let mut rng = Rng(seed);
    let mut counts = Counts::default();
    let mut failures = Vec::new();
    for _ in 0..env_usize("MOTUS_FUZZ_CASES", 2000) {
        let case = generate(&mut rng, &src);
        counts.cases += 1;
        let mut sub = Rng(rng.next());
        let (outcome, panics) = guarded(|| match load(&case, dir.path()) {
            Err(_) => (false, false),
            Ok(None) => (true, false),
            Ok(Some(mut p)) => {
                bound_size(&mut p, 400, &mut sub);
                (true, motus_ocp::transcribe(&p).is_ok())
            }
        });
        match outcome {
            Some((loaded, transcribed)) if panics.is_empty() => {
                counts.loaded += loaded as usize;
                counts.transcribed += transcribed as usize;
            }
            _ => failures.push(report("loading", &case, &panics)),
        }
    }
    if verbose() {
        eprintln!("loader fuzz (seed {seed}): {counts:?}");
    }
    assert!(
        failures.is_empty(),
        "{} of {} mutants panicked; the first:\n{}",
        failures.len(),
        counts.cases,
        failures[0]
    );
    assert!(
        counts.loaded > counts.cases / 10 && counts.transcribed > counts.cases / 20,
        "too few mutants load: {counts:?}"
    );
}

#[test]
fn mutated_tasks_never_panic_the_solver() {
    install_panic_recorder();
    let src = sources();
    let dir = tempfile::tempdir().unwrap();
    let seed = env_usize("MOTUS_FUZZ_SEED", 20050101) as u64 ^ 0x5eed;
    let mut rng = Rng(seed);
    let target = env_usize("MOTUS_FUZZ_SOLVES", 100);
    let mut counts = Counts::default();
    let mut failures = Vec::new();
    let options = SolverOptions {
        max_iterations: 5,
        max_seconds: Some(10.0),
        ..SolverOptions::default()
    };
    let pairs: Vec<(Formulation, DiscretizationKind)> = Formulation::ALL
        .into_iter()
        .flat_map(|f| DiscretizationKind::ALL.into_iter().map(move |d| (f, d)))
        .filter(|&(f, d)| {
            f != Formulation::StateElimination || d == DiscretizationKind::CentralDifference
        })
        .collect();
    while counts.solved < target && counts.cases < 50 * target {
        let mut case = generate(&mut rng, &src);
        if case.task.is_none() {
            continue;
        }
        counts.cases += 1;
        // Every formulation and discretization, whatever the file says.
        let (f, d) = *rng.pick(&pairs);
        case.what
            .push(format!("solved as {} {}", f.as_str(), d.as_str()));
        let mut sub = Rng(rng.next());
        let (outcome, panics) = guarded(|| {
            let Ok(Some(p)) = load(&case, dir.path()) else {
                return (false, false);
            };
            let overrides = MethodOverrides {
                formulation: Some(f),
                discretization: Some(d),
                ..Default::default()
            };
            let Ok(mut p) = p.with_overrides(&overrides) else {
                return (true, false);
            };
            bound_size(&mut p, 40, &mut sub);
            match motus_ocp::solve_problem(&p, &PounceSolver, &options, None, &mut |_| {}) {
                Ok((o, _)) => {
                    // The outcome is usable whatever the status.
                    assert_eq!(o.trajectory.time.len(), o.trajectory.q.len());
                    (true, true)
                }
                Err(_) => (true, false),
            }
        });
        match outcome {
            Some((loaded, solved)) if panics.is_empty() => {
                counts.loaded += loaded as usize;
                counts.solved += solved as usize;
            }
            _ => failures.push(report("solving", &case, &panics)),
        }
    }
    if verbose() {
        eprintln!("solver fuzz (seed {seed}): {counts:?}");
    }
    assert!(
        failures.is_empty(),
        "{} of {} mutants panicked; the first:\n{}",
        failures.len(),
        counts.cases,
        failures[0]
    );
    assert_eq!(counts.solved, target, "too few mutants load: {counts:?}");
}
