//! `cobuild robot-sim` (the simulated arm as a ROS 2 node) and `--spawn-sim`
//! (that node as a child process of the app). The session's side of ROS 2 is
//! `cobuild_plugins::ros`.

use std::process::{Child, ExitCode, Stdio};

use bevy::prelude::*;
use cobuild_ros::sim;

use crate::config::Config;

/// `cobuild robot-sim`.
pub fn robot_sim(
    config: &Config,
    args: &crate::cli::RobotSimArgs,
) -> Result<ExitCode, crate::StartError> {
    node_logging();
    let model = crate::robot::description(config.robot.as_deref(), config).load()?;
    let joints: Vec<sim::SimJoint> = model
        .joints
        .iter()
        .map(|j| sim::SimJoint {
            name: j.name.clone(),
            lower: j.lower,
            upper: j.upper,
            velocity: j.velocity,
        })
        .collect();
    let home = match (&args.home, &config.robot) {
        (Some(h), _) => h.clone(),
        (None, None) => cobuild_robot::site::BUILT_IN_HOME.to_vec(),
        (None, Some(_)) => joints
            .iter()
            .map(|j| 0f64.clamp(j.lower, j.upper))
            .collect(),
    };
    let mut settings = config.ros.settings();
    if let Some(d) = args.domain_id {
        settings.domain_id = Some(d);
    }
    if let Some(ns) = &args.namespace {
        settings.namespace = ns.clone();
    }
    let mut cfg = sim::SimConfig::new(settings, joints, home);
    cfg.rate_hz = args.rate;
    cfg.time_scale = args.time_scale.unwrap_or(config.ros.sim_time_scale);
    let rx = stop_after(args.seconds);
    eprintln!(
        "cobuild robot-sim: {} ({} joints), Ctrl-C to stop",
        model.source,
        model.dof()
    );
    sim::run_sim(cfg, rx)?;
    Ok(ExitCode::SUCCESS)
}

/// Logging for a ROS 2 node run as a command (`robot-sim`, `site-server`):
/// info and up to stderr, `RUST_LOG` to change it; the DDS stack's own
/// chatter only when it is an error.
pub fn node_logging() {
    use bevy::log::tracing_subscriber::{self, EnvFilter};
    let filter = EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| EnvFilter::new(format!("info,{}", crate::QUIET_DEPENDENCIES)));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}

/// What stops a node run as a command: after `seconds` where given, else
/// never (it runs until killed).
pub fn stop_after(seconds: Option<f64>) -> async_channel::Receiver<()> {
    let (tx, rx) = async_channel::bounded(1);
    match seconds {
        Some(s) => {
            std::thread::spawn(move || {
                std::thread::sleep(std::time::Duration::from_secs_f64(s));
                let _ = tx.try_send(());
            });
        }
        None => std::mem::forget(tx),
    }
    rx
}

/// `cobuild robot-sim` as a child of the app (`--spawn-sim`); killed with it.
#[derive(Resource)]
pub struct SimChild(pub Child);

impl Drop for SimChild {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `cobuild robot-sim` with the app's robot, domain and namespace.
pub fn spawn_sim(
    config: &Config,
    args: &crate::cli::RunArgs,
) -> Result<SimChild, crate::StartError> {
    let exe = std::env::current_exe()
        .map_err(|source| crate::StartError::SpawnSim { exe: "cobuild".into(), source })?;
    let mut cmd = std::process::Command::new(&exe);
    cmd.arg("robot-sim");
    if let Some(c) = &args.config {
        cmd.arg("--config").arg(c);
    }
    if let Some(r) = &config.robot {
        cmd.arg("--robot").arg(r);
        for a in &config.robot_args {
            cmd.arg("--robot-arg").arg(a);
        }
        if let Some(l) = &config.robot_joint_limits {
            cmd.arg("--robot-joint-limits").arg(l);
        }
    }
    let domain = config.ros.bridge.domain_id(std::env::var("ROS_DOMAIN_ID").ok().as_deref())?;
    cmd.args(["--domain-id", &domain.to_string()])
        .args(["--namespace", &config.ros.bridge.namespace])
        .args(["--time-scale", &config.ros.sim_time_scale.to_string()])
        .stdin(Stdio::null());
    let child = cmd.spawn().map_err(|source| crate::StartError::SpawnSim { exe: exe.clone(), source })?;
    eprintln!(
        "cobuild: started robot-sim (pid {}) on ROS domain {domain}",
        child.id()
    );
    Ok(SimChild(child))
}
