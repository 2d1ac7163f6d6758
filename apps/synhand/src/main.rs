//! The `synhand` command line ([`synhand::cli`] holds the commands and their dispatch).

use std::process::ExitCode;

/// The control loops of `synhand run` stay off the heap: see `synhand_runtime::rt_alloc`.
#[global_allocator]
static ALLOC: synhand_runtime::rt_alloc::RtAlloc = synhand_runtime::rt_alloc::RtAlloc;

fn main() -> ExitCode {
    synhand::cli::main_with(std::env::args_os())
}
