//! A global allocator that keeps the control loop off the heap and proves it.
//!
//! The node's own code allocates nothing per cycle, but iceoryx2 0.10 does: every published
//! sample takes one small `Rc` (`Publisher::loan_uninit` → `SampleMutUninit::new` →
//! `ChunkMutSharedState::new`, chunk_mut_shared_state.rs:102) and frees it when the sample is
//! sent. [`RtAlloc`] serves such allocations, on a thread inside a [`LoopGuard`], from a fixed
//! pool of [`BLOCKS`] blocks of [`BLOCK`] bytes in static memory, taken and returned with one
//! atomic bit operation (lock-free, no system call, no `malloc`). Anything that does not fit the
//! pool, or that arrives when the pool is exhausted, goes to the system allocator and is
//! *counted*: [`loop_heap_allocations`] is the number of heap allocations the current thread made
//! inside its loop guard, which the node publishes in its status (`heap_allocations`) and the
//! tests require to be 0.
//!
//! Install it in a binary with
//!
//! ```ignore
//! #[global_allocator]
//! static ALLOC: synhand_runtime::rt_alloc::RtAlloc = synhand_runtime::rt_alloc::RtAlloc;
//! ```
//!
//! Without it, [`installed`] is false and the count says nothing (the node reports it as such).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::{Cell, UnsafeCell};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Bytes of one pool block (and the largest allocation the pool serves).
pub const BLOCK: usize = 256;
/// Blocks in the pool.
pub const BLOCKS: usize = 512;
const WORDS: usize = BLOCKS / 64;

#[repr(C, align(64))]
struct Pool(UnsafeCell<[u8; BLOCK * BLOCKS]>);
// SAFETY: blocks are handed out exclusively through the atomic bitmap `USED`.
unsafe impl Sync for Pool {}

static POOL: Pool = Pool(UnsafeCell::new([0; BLOCK * BLOCKS]));
static USED: [AtomicU64; WORDS] = [const { AtomicU64::new(0) }; WORDS];
static INSTALLED: AtomicBool = AtomicBool::new(false);
static POOL_TAKEN: AtomicU64 = AtomicU64::new(0);

thread_local! {
    static IN_LOOP: Cell<bool> = const { Cell::new(false) };
    static HEAP_IN_LOOP: Cell<u64> = const { Cell::new(0) };
}

fn base() -> usize {
    POOL.0.get() as usize
}

fn in_pool(p: *mut u8) -> bool {
    let a = p as usize;
    a >= base() && a < base() + BLOCK * BLOCKS
}

fn take() -> Option<*mut u8> {
    for (w, word) in USED.iter().enumerate() {
        let mut cur = word.load(Ordering::Relaxed);
        while cur != u64::MAX {
            let bit = cur.trailing_ones() as usize;
            match word.compare_exchange_weak(
                cur,
                cur | (1 << bit),
                Ordering::Acquire,
                Ordering::Relaxed,
            ) {
                Ok(_) => {
                    POOL_TAKEN.fetch_add(1, Ordering::Relaxed);
                    return Some((base() + (w * 64 + bit) * BLOCK) as *mut u8);
                }
                Err(now) => cur = now,
            }
        }
    }
    None
}

fn give(p: *mut u8) {
    let i = (p as usize - base()) / BLOCK;
    USED[i / 64].fetch_and(!(1u64 << (i % 64)), Ordering::Release);
}

fn in_loop() -> bool {
    IN_LOOP.try_with(|f| f.get()).unwrap_or(false)
}

fn count_heap() {
    let _ = HEAP_IN_LOOP.try_with(|c| c.set(c.get() + 1));
}

/// The allocator. Outside a [`LoopGuard`] it is the system allocator.
pub struct RtAlloc;

// SAFETY: every pointer handed out is either a distinct, aligned pool block (BLOCK bytes,
// 64-byte aligned, size and alignment checked) or the system allocator's; `dealloc` and
// `realloc` tell them apart by address.
unsafe impl GlobalAlloc for RtAlloc {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if !INSTALLED.load(Ordering::Relaxed) {
            INSTALLED.store(true, Ordering::Relaxed);
        }
        if in_loop() {
            if l.size() <= BLOCK && l.align() <= 64 {
                if let Some(p) = take() {
                    return p;
                }
            }
            count_heap();
        }
        System.alloc(l)
    }

    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        if in_pool(p) {
            give(p)
        } else {
            System.dealloc(p, l)
        }
    }

    unsafe fn realloc(&self, p: *mut u8, l: Layout, new_size: usize) -> *mut u8 {
        if in_pool(p) {
            if new_size <= BLOCK {
                return p;
            }
            let Ok(nl) = Layout::from_size_align(new_size, l.align()) else {
                return std::ptr::null_mut();
            };
            let q = self.alloc(nl);
            if !q.is_null() {
                std::ptr::copy_nonoverlapping(p, q, l.size().min(new_size));
                give(p);
            }
            return q;
        }
        if in_loop() {
            count_heap();
        }
        System.realloc(p, l, new_size)
    }
}

/// While alive, the current thread is "in the loop": small allocations come from the pool, and
/// heap allocations are counted.
pub struct LoopGuard {
    was: bool,
}

impl LoopGuard {
    pub fn enter() -> Self {
        let was = in_loop();
        let _ = IN_LOOP.try_with(|f| f.set(true));
        LoopGuard { was }
    }
}

impl Drop for LoopGuard {
    fn drop(&mut self) {
        let was = self.was;
        let _ = IN_LOOP.try_with(|f| f.set(was));
    }
}

/// Heap allocations the current thread made inside loop guards.
pub fn loop_heap_allocations() -> u64 {
    HEAP_IN_LOOP.try_with(|c| c.get()).unwrap_or(0)
}

/// Pool blocks handed out so far (all threads).
pub fn pool_allocations() -> u64 {
    POOL_TAKEN.load(Ordering::Relaxed)
}

/// Whether [`RtAlloc`] is this program's global allocator (once anything was allocated).
pub fn installed() -> bool {
    INSTALLED.load(Ordering::Relaxed)
}
