//! Solving the paper's case 1 (differential inclusion, central differences,
//! N = 50) with the compact interior-point method allocates nothing per
//! iteration after the first: a counting global allocator (in this test
//! binary only) counts this thread's heap allocations between successive
//! observer calls, which come once per iteration. They include the
//! transcription's evaluations.

use motus_ocp::task::load_task;
use motus_solve::{InteriorPoint, NlpSolver, SolveStatus, SolverOptions};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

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

#[test]
fn case_1_iterations_allocate_nothing() {
    let task = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/arm/case1.toml");
    let task = load_task(&task, &Default::default()).expect("case 1 loads");
    let (mut nlp, _) = motus_ocp::transcribe(&task).expect("case 1 transcribes");
    let options = SolverOptions::default();
    // Room for every report, so that recording one allocates nothing.
    let mut seen = Vec::with_capacity(options.max_iterations + 1);
    let solution = InteriorPoint.solve(&mut nlp, &options, &mut |_| seen.push(allocations()));
    assert_eq!(solution.status, SolveStatus::Solved);
    assert_eq!(seen.len(), solution.iterations + 1);
    let between: Vec<usize> = seen.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(
        between.len() >= 3,
        "too few iterations to judge: {between:?}"
    );
    // Interval 0 is iteration 0, the first.
    assert!(
        between[1..].iter().all(|&a| a == 0),
        "allocations per iteration: {between:?}"
    );
}
