//! The cases of a sweep and the order they run in: warm-start clusters, each a tree
//! whose every case starts from its parent's solution, solved level by level. The
//! trees depend only on the sweep (never on timing, threads or shards), so every
//! case's start, and so its result, is the same in every run.
//!
//! * With a grid: one cluster per (task, subject, block of `grid_block`^3 grid
//!   points); the root is the block's point nearest its centre, and each other point's
//!   parent is its predecessor in a breadth-first walk over the 6-neighbour grid
//!   (neighbours in a fixed order), a point one step nearer the root.
//! * Without: one cluster per (task, block of `subject_block` subjects in order of
//!   sex, stature and mass); the tree is the balanced binary tree of that order (the
//!   root the median subject), so a parent is a subject of similar size.
//!
//! Clusters go to shards whole: shard I of N runs the clusters whose index is I mod N.

use super::sweep::Sweep;

/// One case: a task for a subject, at a grid point or the task's own target.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    pub id: String,
    pub task: usize,
    pub subject: usize,
    pub grid_point: Option<usize>,
}

/// A warm-start tree: its cases by level (the root alone first), and each case's
/// parent (an index into `cases`).
#[derive(Debug, Clone, PartialEq)]
pub struct Cluster {
    pub cases: Vec<Case>,
    pub parent: Vec<Option<usize>>,
    pub levels: Vec<Vec<usize>>,
}

pub fn case_id(task: usize, subject: usize, grid_point: Option<usize>) -> String {
    match grid_point {
        Some(g) => format!("t{task:02}-s{subject:04}-g{g:05}"),
        None => format!("t{task:02}-s{subject:04}"),
    }
}

/// Every case of the sweep, in id order.
pub fn all_cases(sweep: &Sweep) -> Vec<Case> {
    let mut out = Vec::new();
    for t in 0..sweep.tasks.len() {
        for s in 0..sweep.subjects.len() {
            match &sweep.grid {
                Some(g) => out.extend((0..g.len()).map(|p| Case {
                    id: case_id(t, s, Some(p)),
                    task: t,
                    subject: s,
                    grid_point: Some(p),
                })),
                None => out.push(Case {
                    id: case_id(t, s, None),
                    task: t,
                    subject: s,
                    grid_point: None,
                }),
            }
        }
    }
    out
}

/// The warm-start clusters, in a fixed order.
pub fn clusters(sweep: &Sweep) -> Vec<Cluster> {
    let warm = sweep.warm_start.enabled;
    let mut out = Vec::new();
    for t in 0..sweep.tasks.len() {
        match &sweep.grid {
            Some(g) => {
                let b = sweep.warm_start.grid_block;
                let blocks = g.count.map(|c| c.div_ceil(b));
                for s in 0..sweep.subjects.len() {
                    for bz in 0..blocks[2] {
                        for by in 0..blocks[1] {
                            for bx in 0..blocks[0] {
                                let lo = [bx * b, by * b, bz * b];
                                let hi = [0, 1, 2].map(|a| (lo[a] + b).min(g.count[a]));
                                out.push(grid_cluster(g, t, s, lo, hi, warm));
                            }
                        }
                    }
                }
            }
            None => {
                let mut order: Vec<usize> = (0..sweep.subjects.len()).collect();
                order.sort_by(|&a, &b| {
                    let (pa, pb) = (&sweep.subjects[a].person, &sweep.subjects[b].person);
                    (pa.sex, pa.stature, pa.mass, a)
                        .partial_cmp(&(pb.sex, pb.stature, pb.mass, b))
                        .expect("finite sizes")
                });
                for chunk in order.chunks(sweep.warm_start.subject_block) {
                    out.push(subject_cluster(t, chunk, warm));
                }
            }
        }
    }
    out
}

fn grid_cluster(
    g: &super::sweep::Grid,
    t: usize,
    s: usize,
    lo: [usize; 3],
    hi: [usize; 3],
    warm: bool,
) -> Cluster {
    // The point nearest the block's centre (ties: the lowest index).
    let centre = [0, 1, 2].map(|a| (lo[a] + hi[a] - 1) as f64 / 2.0);
    let mut root = lo;
    let mut best = f64::INFINITY;
    for k in lo[2]..hi[2] {
        for j in lo[1]..hi[1] {
            for i in lo[0]..hi[0] {
                let d = (i as f64 - centre[0]).powi(2)
                    + (j as f64 - centre[1]).powi(2)
                    + (k as f64 - centre[2]).powi(2);
                if d < best - 1e-12 {
                    best = d;
                    root = [i, j, k];
                }
            }
        }
    }
    let mut cases = Vec::new();
    let mut parent = Vec::new();
    let mut depth = Vec::new();
    let mut slot = std::collections::HashMap::new();
    let mut queue = std::collections::VecDeque::new();
    let push = |ijk: [usize; 3],
                p: Option<usize>,
                d: usize,
                cases: &mut Vec<Case>,
                parent: &mut Vec<Option<usize>>,
                depth: &mut Vec<usize>| {
        let gp = g.linear(ijk);
        cases.push(Case {
            id: case_id(t, s, Some(gp)),
            task: t,
            subject: s,
            grid_point: Some(gp),
        });
        parent.push(p);
        depth.push(d);
        cases.len() - 1
    };
    let r = push(root, None, 0, &mut cases, &mut parent, &mut depth);
    slot.insert(root, r);
    queue.push_back(root);
    while let Some(at) = queue.pop_front() {
        let here = slot[&at];
        for (axis, step) in [(0, -1i64), (0, 1), (1, -1), (1, 1), (2, -1), (2, 1)] {
            let v = at[axis] as i64 + step;
            if v < lo[axis] as i64 || v >= hi[axis] as i64 {
                continue;
            }
            let mut next = at;
            next[axis] = v as usize;
            if slot.contains_key(&next) {
                continue;
            }
            let d = depth[here] + 1;
            let p = if warm { Some(here) } else { None };
            let k = push(next, p, d, &mut cases, &mut parent, &mut depth);
            slot.insert(next, k);
            queue.push_back(next);
        }
    }
    levels_of(cases, parent, &depth, warm)
}

fn subject_cluster(t: usize, sorted: &[usize], warm: bool) -> Cluster {
    let mut cases = Vec::new();
    let mut parent = Vec::new();
    let mut depth = Vec::new();
    // Balanced binary tree over the sorted subjects: the middle of each range is the
    // parent of the middles of its two halves.
    let mut stack = vec![(0usize, sorted.len(), None::<usize>, 0usize)];
    while let Some((a, b, p, d)) = stack.pop() {
        if a >= b {
            continue;
        }
        let m = (a + b) / 2;
        let s = sorted[m];
        cases.push(Case {
            id: case_id(t, s, None),
            task: t,
            subject: s,
            grid_point: None,
        });
        parent.push(if warm { p } else { None });
        depth.push(d);
        let here = cases.len() - 1;
        stack.push((m + 1, b, Some(here), d + 1));
        stack.push((a, m, Some(here), d + 1));
    }
    levels_of(cases, parent, &depth, warm)
}

fn levels_of(cases: Vec<Case>, parent: Vec<Option<usize>>, depth: &[usize], warm: bool) -> Cluster {
    let levels = if warm {
        let max = depth.iter().copied().max().unwrap_or(0);
        let mut levels = vec![Vec::new(); max + 1];
        for (i, &d) in depth.iter().enumerate() {
            levels[d].push(i);
        }
        levels
    } else {
        vec![(0..cases.len()).collect()]
    };
    Cluster {
        cases,
        parent,
        levels,
    }
}

/// Shard `index` of `count` (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// `I/N` with 0 <= I < N.
    pub fn parse(text: &str) -> Result<Shard, String> {
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| format!("`{text}`: give the shard as I/N, e.g. 0/3"))?;
        let index: usize = i
            .trim()
            .parse()
            .map_err(|_| format!("`{text}`: `{i}` is not a shard index"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("`{text}`: `{n}` is not a shard count"))?;
        if count == 0 || index >= count {
            return Err(format!(
                "`{text}`: the index must be between 0 and N - 1 = {}",
                count.saturating_sub(1)
            ));
        }
        Ok(Shard { index, count })
    }

    /// The shard a scheduler's array index gives: Slurm's `SLURM_ARRAY_TASK_ID` (less
    /// `SLURM_ARRAY_TASK_MIN`) of `SLURM_ARRAY_TASK_COUNT`, or a Kubernetes Indexed
    /// Job's `JOB_COMPLETION_INDEX` of `JOB_COMPLETIONS` (which the Job sets from its
    /// `completions`; Kubernetes does not).
    pub fn from_env(var: &dyn Fn(&str) -> Option<String>) -> Result<Option<Shard>, String> {
        let num = |name: &str| -> Result<Option<usize>, String> {
            match var(name) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse()
                    .map(Some)
                    .map_err(|_| format!("{name}={v}: not a number")),
            }
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let count = num("SLURM_ARRAY_TASK_COUNT")?
                .ok_or("SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not")?;
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let index = id
                .checked_sub(min)
                .ok_or("SLURM_ARRAY_TASK_ID is below SLURM_ARRAY_TASK_MIN")?;
            return Shard::parse(&format!("{index}/{count}")).map(Some);
        }
        if let Some(index) = num("JOB_COMPLETION_INDEX")? {
            let count = num("JOB_COMPLETIONS")?.ok_or(
                "JOB_COMPLETION_INDEX is set but JOB_COMPLETIONS is not: set it in the Job's env to its completions",
            )?;
            return Shard::parse(&format!("{index}/{count}")).map(Some);
        }
        Ok(None)
    }

    pub fn has(&self, cluster: usize) -> bool {
        cluster % self.count == self.index
    }

    pub fn is_whole(&self) -> bool {
        self.count == 1
    }
}
