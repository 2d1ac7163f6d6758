//! `synhand figures`: every figure the README shows, in one command.

use std::path::PathBuf;
use synhand_core::Error;

/// The hands of the README's contact sheet (`hands-midpoint.svg`).
pub const SHEET_HANDS: [&str; 8] = [
    "paradigmatic",
    "dlr-hit2",
    "modular",
    "allegro",
    "leap",
    "shadow",
    "dclaw",
    "barrett",
];

/// Regenerate every figure the README shows: the synergy charts (`synergy-figures`), the reach
/// to grasp on every example hand (`examples`), the hands at mid-range (`hand sheet`), the
/// grasp net's held-out grasps (`grasp-net evaluate --svg`), the virtual-sphere fidelity on
/// DLR/HIT II (`fidelity --svg`) and the EMG-LTI model's correlations on synthetic data
/// (`emg-lti identify --synthetic 1 --svg`). `-o apps/synhand/docs` rewrites the
/// README's own.
#[derive(clap::Args, Debug, Clone)]
pub struct FiguresArgs {
    #[arg(short, long, default_value = "out/figures")]
    pub output: PathBuf,
}

impl FiguresArgs {
    /// `synhand figures`.
    pub fn run(self) -> Result<(), Error> {
        let out = self.output;
        super::synergies::SynergyFiguresArgs {
            output: out.clone(),
            json: false,
        }
        .run()?;
        super::play::ExamplesArgs {
            output: out.clone(),
            json: false,
        }
        .run()?;
        super::hands::HandCommand::Sheet {
            hands: SHEET_HANDS.iter().map(|h| h.to_string()).collect(),
            output: out.join("hands-midpoint.svg"),
            view: "30,25".into(),
            posture: "midpoint".into(),
            columns: 4,
            json: false,
        }
        .run()?;
        crate::grasp_net::GraspNetCommand::Evaluate {
            model: None,
            seeds: None,
            svg: Some(out.join("grasp-net-held-out.svg")),
            view: "-60,25".into(),
            json: false,
        }
        .run()?;
        super::mapping::FidelityArgs {
            configs: ["virtual-sphere", "joint-to-joint", "fingertip"]
                .iter()
                .map(|m| crate::shipped(&format!("apps/synhand/configs/mapping/dlr-hit2-{m}.toml")))
                .collect(),
            synergies: 3,
            svg: Some(out.join("fidelity-dlr-hit2.svg")),
            json: false,
        }
        .run()?;
        // The README's synthetic identification (its defaults: order 8, 30 trials, orders 1-12).
        crate::emg::identify(&crate::emg::IdentifyArgs {
            synthetic: Some(1),
            true_order: 8,
            emg: None,
            glove: None,
            trials: 30,
            max_order: 12,
            poles: None,
            trajectory: None,
            output: None,
            svg: Some(out.join("emg-lti-correlations.svg")),
            json: false,
        })
    }
}
