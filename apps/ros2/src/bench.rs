//! Latency through the ROS 2 bridge: a ROS 2 peer in this process (ros2-client) sends an input
//! on the input topic at each period and waits for the first command on the commands topic whose
//! positions differ from the last one (every input changes the command: a small sine), so the
//! latency is publish → DDS → bridge → node → bridge → DDS → receipt.

use crate::msg::{Float64MultiArray, JointStateMsg, MultiArrayDimension, MultiArrayLayout};
use crate::{domain_id, qos, ros_name, Topics};
use ros2_client::{Context, ContextOptions, MessageTypeName, NodeName, NodeOptions};
use std::time::{Duration, Instant};
use synhand_core::wire;
use synhand_core::Config;
use synhand_runtime::bench::PingPong;
use synhand_runtime::RuntimeError;

fn err(what: &str) -> impl Fn(String) -> RuntimeError + '_ {
    move |m| RuntimeError::Other(format!("ROS 2 benchmark, {what}: {m}"))
}

/// Ping-pong through the bridge of `config` at `rate` for `seconds` (after `warmup_s`).
pub fn ping_pong(
    config: &Config,
    rate: f64,
    seconds: f64,
    warmup_s: f64,
) -> Result<PingPong, RuntimeError> {
    let hand_id = synhand_runtime::hand_id(config);
    let topics = Topics::new(&config.ros2, &hand_id);
    let mut monitor = synhand_runtime::client::Monitor::for_config(config)?;
    if !monitor.wait_until(Duration::from_secs(30), |m| m.schema().is_some()) {
        return Err(err("schema")("no node's schema within 30 s".into()));
    }
    let names: Vec<String> = monitor
        .schema()
        .map(|s| {
            s.inputs[..s.n_inputs as usize]
                .iter()
                .map(|n| wire::name_str(n).to_string())
                .collect()
        })
        .unwrap_or_default();
    let context = Context::with_options(ContextOptions::new().domain_id(domain_id(&config.ros2)?))
        .map_err(|e| err("context")(format!("{e:?}")))?;
    let mut node = context
        .new_node(
            NodeName::new("/", "synhand_bench").map_err(|e| err("node")(format!("{e:?}")))?,
            NodeOptions::new().enable_rosout(false),
        )
        .map_err(|e| err("node")(format!("{e:?}")))?;
    let q = qos(&config.ros2);
    let t_in = node
        .create_topic(
            &ros_name(&topics.input)?,
            MessageTypeName::new("std_msgs", "Float64MultiArray"),
            &q,
        )
        .map_err(|e| err("topic")(format!("{e:?}")))?;
    let t_cmd = node
        .create_topic(
            &ros_name(&topics.commands)?,
            MessageTypeName::new("sensor_msgs", "JointState"),
            &q,
        )
        .map_err(|e| err("topic")(format!("{e:?}")))?;
    let input = node
        .create_publisher::<Float64MultiArray>(&t_in, None)
        .map_err(|e| err("publisher")(format!("{e:?}")))?;
    let commands = node
        .create_subscription::<JointStateMsg>(&t_cmd, None)
        .map_err(|e| err("subscription")(format!("{e:?}")))?;
    let layout = MultiArrayLayout {
        dim: names
            .iter()
            .map(|n| MultiArrayDimension {
                label: n.clone(),
                size: 1,
                stride: 1,
            })
            .collect(),
        data_offset: 0,
    };
    // Wait until the bridge is discovered both ways: a command arrives, and an input is
    // answered.
    let t0 = Instant::now();
    let mut last: Vec<f64> = Vec::new();
    let mut discovered = false;
    while t0.elapsed() < Duration::from_secs(30) && !discovered {
        let _ = input.publish(Float64MultiArray {
            layout: layout.clone(),
            data: vec![0.0; names.len()],
        });
        std::thread::sleep(Duration::from_millis(50));
        while let Ok(Some((m, _))) = commands.take() {
            last = m.position;
            discovered = true;
        }
    }
    if !discovered {
        return Err(err("discovery")(
            "no command from the bridge within 30 s".into(),
        ));
    }
    let period = Duration::from_secs_f64(1.0 / rate);
    let timeout = Duration::from_millis(50).max(period);
    let warm = (warmup_s * rate) as u64;
    let total = warm + (seconds * rate).round() as u64;
    let mut latency = Vec::with_capacity(total as usize);
    let mut on_time = 0;
    let mut next = Instant::now() + period;
    for k in 0..total {
        while Instant::now() < next {
            while let Ok(Some((m, _))) = commands.take() {
                last = m.position;
            }
            std::hint::spin_loop();
        }
        let x = 0.05 * (k as f64 * 0.01).sin() + 0.001 * ((k % 2) as f64);
        let sent = Instant::now();
        input
            .publish(Float64MultiArray {
                layout: layout.clone(),
                data: vec![x; names.len()],
            })
            .map_err(|e| err("publish")(format!("{e:?}")))?;
        let answered = loop {
            let mut got = None;
            while let Ok(Some((m, _))) = commands.take() {
                if m.position != last && got.is_none() {
                    got = Some(Instant::now());
                }
                last = m.position;
            }
            if got.is_some() {
                break got;
            }
            if sent.elapsed() > timeout {
                break None;
            }
            std::hint::spin_loop();
        };
        next += period;
        if k >= warm {
            if let Some(t) = answered {
                let d = t - sent;
                latency.push(d.as_secs_f64() * 1e6);
                if d < period {
                    on_time += 1;
                }
            }
        }
        let now = Instant::now();
        if now > next + period {
            next = now;
        }
    }
    Ok(PingPong {
        sent: total - warm,
        latency,
        to_node: Vec::new(),
        on_time,
    })
}
