//! The compact interior-point method allocates its work vectors when a solve
//! starts and nothing per iteration after the first. A counting global
//! allocator (in this test binary only) counts the heap allocations of this
//! thread between successive observer calls, which come once per iteration.

mod common;

use common::{BoxQuadratic, Chain, Hs071};
use motus_solve::{InteriorPoint, Nlp, NlpSolver, SolveStatus, SolverOptions, WarmStart};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    /// Allocations (and reallocations) made by this thread so far.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count_one() {
    // `try_with`: the allocator may be called while the thread shuts down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

struct Counting;

// SAFETY: every call is forwarded to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

/// Solves with [`InteriorPoint`] and returns the status and the allocations
/// between observer calls k and k + 1, for every k.
fn allocations_per_iteration(
    nlp: &mut dyn Nlp,
    options: &SolverOptions,
) -> (SolveStatus, Vec<usize>) {
    // Room for every report, so that recording one allocates nothing.
    let mut seen = Vec::with_capacity(options.max_iterations + 1);
    let solution = InteriorPoint.solve(nlp, options, &mut |_| seen.push(allocations()));
    assert_eq!(seen.len(), solution.iterations + 1);
    let between = seen.windows(2).map(|w| w[1] - w[0]).collect();
    (solution.status, between)
}

fn assert_none_after_the_first(name: &str, nlp: &mut dyn Nlp, options: &SolverOptions) {
    let (status, between) = allocations_per_iteration(nlp, options);
    assert_eq!(status, SolveStatus::Solved, "{name}");
    assert!(between.len() >= 3, "{name}: too few iterations to judge");
    // Interval 0 is iteration 0, the first.
    assert_eq!(
        &between[1..],
        vec![0; between.len() - 1],
        "{name}: allocations per iteration {between:?}"
    );
}

#[test]
fn the_counter_counts() {
    let before = allocations();
    let boxed = std::hint::black_box(Box::new(1.0f64));
    assert_eq!(allocations(), before + 1);
    drop(boxed);
}

#[test]
fn iterations_allocate_nothing() {
    let options = SolverOptions::default();
    assert_none_after_the_first("hs071", &mut Hs071::new(), &options);
    assert_none_after_the_first("box quadratic", &mut BoxQuadratic, &options);
    assert_none_after_the_first("chain", &mut Chain::new(200), &options);
}

#[test]
fn warm_started_iterations_allocate_nothing() {
    let options = SolverOptions::default();
    let mut nlp = Hs071::new();
    let first = InteriorPoint.solve(&mut nlp, &options, &mut |_| {});
    assert_eq!(first.status, SolveStatus::Solved);
    let warm = SolverOptions {
        warm_start: Some(WarmStart::from_solution(&first)),
        ..SolverOptions::default()
    };
    let (status, between) = allocations_per_iteration(&mut nlp, &warm);
    assert_eq!(status, SolveStatus::Solved);
    assert!(between.iter().skip(1).all(|&a| a == 0), "{between:?}");
}
