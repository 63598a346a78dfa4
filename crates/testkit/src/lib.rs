//! Test support shared by the crates' test suites (a dev-dependency only).
//!
//! [`CountingAllocator`] counts heap allocations per thread, so a test can assert that a hot path
//! allocates nothing once its workspace exists:
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: kinesight_testkit::CountingAllocator = kinesight_testkit::CountingAllocator;
//!
//! let (count, _) = kinesight_testkit::allocations(|| robot.forward_kinematics(&q, &mut data));
//! assert_eq!(count, 0);
//! ```

//!
//! [`testdata`] finds the shared test data (`$KINESIGHT_TESTDATA`, else `../shared/testdata`
//! beside the repository) and says on stderr when it is absent, so a test can skip.

#![warn(missing_docs)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

/// The system allocator, counting allocations and reallocations on the calling thread (per
/// thread, so tests running in parallel do not see each other's).
pub struct CountingAllocator;

#[inline]
fn count() {
    // try_with: the counter may already be gone while the thread shuts down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// The number of allocations `f` makes on this thread, and its result. Meaningful only in a
/// test binary whose global allocator is [`CountingAllocator`].
pub fn allocations<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let before = ALLOCATIONS.with(Cell::get);
    let r = f();
    (ALLOCATIONS.with(Cell::get) - before, r)
}

/// A folder of the shared test data: `$KINESIGHT_TESTDATA/sub`, else
/// `../shared/testdata/sub` beside the repository. `None` (after saying so on stderr) when it is
/// absent, so tests can skip as OpenCV's do when their test-data path is not set; under CI (`CI`
/// set and not `false` or `0`) a missing folder panics instead, so that a test whose data is gone
/// fails rather than passes.
///
/// # Panics
///
/// Under CI, when the folder is absent.
pub fn testdata(sub: &str) -> Option<std::path::PathBuf> {
    let root =
        std::env::var_os("KINESIGHT_TESTDATA").map(std::path::PathBuf::from).unwrap_or_else(|| {
            std::path::PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../../shared/testdata"
            ))
        });
    let dir = root.join(sub);
    if dir.is_dir() {
        Some(dir)
    } else {
        let ci = std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false" && v != "0");
        assert!(
            !ci,
            "test data {} not found under CI (set KINESIGHT_TESTDATA to the shared testdata folder)",
            dir.display()
        );
        eprintln!(
            "SKIPPED: test data {} not found (set KINESIGHT_TESTDATA to the shared testdata folder)",
            dir.display()
        );
        None
    }
}
