//! `synhand view`: the 3-D viewer ([`synhand_viewer`]), served on loopback.

use std::io::Write;
use std::path::PathBuf;
use synhand_core::Error;

/// Show a config's source and target hands side by side in 3-D in the browser, with a slider per
/// input that steps the real pipeline, the source's grasp library and a program's timeline.
#[derive(clap::Args, Debug, Clone)]
pub struct ViewArgs {
    pub config: PathBuf,
    /// Port on 127.0.0.1 (0: any free port; the address is printed).
    #[arg(long, default_value = "8765")]
    pub port: u16,
    /// A grasp program to play back on the page's timeline.
    #[arg(long)]
    pub program: Option<PathBuf>,
    /// Follow the config's running node (`synhand run`): show its posture and commands.
    #[arg(long)]
    pub live: bool,
}

impl ViewArgs {
    /// `synhand view`: builds the session (errors name the config or program), prints the
    /// page's address and serves until interrupted.
    pub fn run(self) -> Result<(), Error> {
        let reg = crate::registry();
        let session = synhand_viewer::Session::new(
            &self.config,
            &reg,
            synhand_viewer::SessionOptions {
                program: self.program.clone(),
                live: self.live,
            },
        )?;
        let server = synhand_viewer::server::Server::bind(session, self.port)
            .map_err(|e| Error::io("--port", e))?;
        println!("synhand view: http://{}/  (Ctrl-C to stop)", server.addr());
        let _ = std::io::stdout().flush();
        server.run();
        Ok(())
    }
}
