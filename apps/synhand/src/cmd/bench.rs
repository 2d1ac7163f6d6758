//! `synhand bench`: the hot paths, timed.

use synhand_core::Error;

/// Time the hot paths (build with --release).
#[derive(clap::Args, Debug, Clone)]
pub struct BenchArgs {
    /// Fewer iterations (a smoke run).
    #[arg(long)]
    pub quick: bool,
    /// Only the grasp-analysis figures.
    #[arg(long)]
    pub grasp_only: bool,
    /// Only the hand-keypoints figures.
    #[arg(long)]
    pub keypoints_only: bool,
    #[arg(long)]
    pub json: bool,
}

impl BenchArgs {
    /// `synhand bench`.
    pub fn run(self) -> Result<(), Error> {
        let reg = crate::registry();
        let Self {
            quick,
            grasp_only,
            keypoints_only,
            json,
        } = self;
        let r = if grasp_only {
            crate::bench::run_grasp(&reg, quick)?
        } else if keypoints_only {
            crate::bench::run_keypoints(&reg, quick)?
        } else {
            crate::bench::run(&reg, quick)?
        };
        if json {
            super::print_json(&r);
        } else {
            println!(
                "machine: {} ({} cores), {} build",
                r.machine, r.cores, r.profile
            );
            for f in &r.figures {
                println!(
                    "  {:<90} median {:>9.1} ns  min {:>9.1} ns",
                    f.name, f.median_ns, f.min_ns
                );
            }
        }
        Ok(())
    }
}
