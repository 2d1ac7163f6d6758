//! Subscribe to a hand's services from any program: tests, monitors, a GUI.

use crate::{ipc, RuntimeError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};
use synhand_core::wire::{self, Command, JointState, Layout, Posture, Schema, Services, Status};
use synhand_core::Config;

/// Subscribers to everything a node and a hand publish. The layouts are learnt from the
/// services' attributes, so a monitor needs only the hand id and the service names.
pub struct Monitor {
    pub services: Services,
    pub hand_id: String,
    command: Option<Subscriber<ipc::Service, Command, ()>>,
    state: Option<Subscriber<ipc::Service, JointState, ()>>,
    status: Option<Subscriber<ipc::Service, Status, ()>>,
    posture: Option<Subscriber<ipc::Service, Posture, ()>>,
    schema: Option<Subscriber<ipc::Service, Schema, ()>>,
    iox: Node<ipc::Service>,
    last_command: Option<Command>,
    last_state: Option<JointState>,
    last_status: Option<Status>,
    last_posture: Option<Posture>,
    last_schema: Option<Box<Schema>>,
}

impl Monitor {
    /// A monitor of the hand a config runs (its `[runtime]` section).
    pub fn for_config(config: &Config) -> Result<Self, RuntimeError> {
        let hand_id = crate::hand_id(config);
        Self::new(Services::new(&config.runtime, &hand_id), hand_id)
    }

    pub fn new(services: Services, hand_id: String) -> Result<Self, RuntimeError> {
        let iox = crate::iox_node("synhand-monitor", &hand_id)?;
        Ok(Self {
            services,
            hand_id,
            command: None,
            state: None,
            status: None,
            posture: None,
            schema: None,
            iox,
            last_command: None,
            last_state: None,
            last_status: None,
            last_posture: None,
            last_schema: None,
        })
    }

    /// Connects to the services that exist now (call again to pick up later ones).
    pub fn connect(&mut self) -> Result<(), RuntimeError> {
        fn sub<T: std::fmt::Debug + ZeroCopySend>(
            iox: &Node<ipc::Service>,
            slot: &mut Option<Subscriber<ipc::Service, T, ()>>,
            name: &str,
            qos: wire::Qos,
        ) -> Result<(), RuntimeError> {
            if slot.is_some() {
                return Ok(());
            }
            if let Some((f, _)) = wire::open_existing::<T>(iox, name, qos)? {
                *slot = Some(
                    f.subscriber_builder()
                        .buffer_size(qos.buffer)
                        .create()
                        .map_err(ipc("monitor subscriber"))?,
                );
            }
            Ok(())
        }
        sub(
            &self.iox,
            &mut self.command,
            &self.services.command,
            wire::COMMAND_QOS,
        )?;
        sub(
            &self.iox,
            &mut self.state,
            &self.services.state,
            wire::MONITOR_QOS,
        )?;
        sub(
            &self.iox,
            &mut self.status,
            &self.services.status,
            wire::MONITOR_QOS,
        )?;
        sub(
            &self.iox,
            &mut self.posture,
            &self.services.posture,
            wire::MONITOR_QOS,
        )?;
        sub(
            &self.iox,
            &mut self.schema,
            &self.services.schema,
            wire::SCHEMA_QOS,
        )?;
        Ok(())
    }

    /// Takes every message waiting; calls `on_command` for each command in order.
    pub fn poll_with(&mut self, mut on_command: impl FnMut(&Command)) {
        if let Some(s) = &self.command {
            while let Ok(Some(m)) = s.receive() {
                on_command(&m);
                self.last_command = Some(*m);
            }
        }
        if let Some(s) = &self.state {
            while let Ok(Some(m)) = s.receive() {
                self.last_state = Some(*m);
            }
        }
        if let Some(s) = &self.status {
            while let Ok(Some(m)) = s.receive() {
                self.last_status = Some(*m);
            }
        }
        if let Some(s) = &self.posture {
            while let Ok(Some(m)) = s.receive() {
                self.last_posture = Some(*m);
            }
        }
        if let Some(s) = &self.schema {
            while let Ok(Some(m)) = s.receive() {
                self.last_schema = Some(Box::new(*m));
            }
        }
    }

    pub fn poll(&mut self) {
        self.poll_with(|_| {});
    }
    pub fn command(&self) -> Option<&Command> {
        self.last_command.as_ref()
    }
    pub fn state(&self) -> Option<&JointState> {
        self.last_state.as_ref()
    }
    pub fn status(&self) -> Option<&Status> {
        self.last_status.as_ref()
    }
    pub fn posture(&self) -> Option<&Posture> {
        self.last_posture.as_ref()
    }
    pub fn schema(&self) -> Option<&Schema> {
        self.last_schema.as_deref()
    }

    /// Connects and polls until `done(self)` or `timeout`; says whether `done` came true.
    pub fn wait_until(&mut self, timeout: Duration, mut done: impl FnMut(&Self) -> bool) -> bool {
        let t0 = Instant::now();
        loop {
            let _ = self.connect();
            self.poll();
            if done(self) {
                return true;
            }
            if t0.elapsed() > timeout {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

/// The input layout a node declares, read from its input service (`None` if there is none).
pub fn input_layout(config: &Config) -> Result<Option<Layout>, RuntimeError> {
    let hand_id = crate::hand_id(config);
    let services = Services::new(&config.runtime, &hand_id);
    let iox = crate::iox_node("synhand-query", &hand_id)?;
    Ok(wire::open_existing::<wire::Input>(&iox, &services.input, wire::INPUT_QOS)?.map(|(_, l)| l))
}
