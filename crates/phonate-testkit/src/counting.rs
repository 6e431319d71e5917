//! A counting global allocator for the no-allocation check: a test binary
//! installs it with [`crate::install_counting_allocator!`] and passes
//! [`allocations_on_this_thread`] to [`crate::check_no_allocation`].
//!
//! The counter is per thread, so tests running in parallel in the same binary
//! do not disturb each other's counts. A global allocator is process-global, so
//! the library cannot install it itself: only a binary (a test target) may.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    // Const-initialized and without a destructor: accessing it never allocates.
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn bump() {
    let _ = COUNT.try_with(|c| c.set(c.get() + 1));
}

/// The system allocator, counting every allocation and reallocation made on the calling thread.
pub struct CountingAllocator;

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc(l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        bump();
        unsafe { System.realloc(p, l, n) }
    }
}

/// Allocations made so far on this thread (0 forever if the allocator is not installed).
pub fn allocations_on_this_thread() -> usize {
    COUNT.try_with(|c| c.get()).unwrap_or(0)
}

/// Installs [`CountingAllocator`] as the `#[global_allocator]` of the calling
/// binary. Use it once, at the top level of a test file:
///
/// ```text
/// phonate_testkit::install_counting_allocator!();
///
/// #[test]
/// fn when_stepping_my_node_expect_no_allocation() {
///     let info = phonate_core::params::lookup("my_node").unwrap();
///     phonate_testkit::check_no_allocation(&info, &Default::default(), &phonate_testkit::counting::allocations_on_this_thread).unwrap();
/// }
/// ```
#[macro_export]
macro_rules! install_counting_allocator {
    () => {
        #[global_allocator]
        static PHONATE_TESTKIT_COUNTING_ALLOCATOR: $crate::counting::CountingAllocator = $crate::counting::CountingAllocator;
    };
}
