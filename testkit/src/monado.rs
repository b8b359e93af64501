//! Monado, the open-source OpenXR runtime, as the VR tests' peer: its service
//! built once by `scripts/setup-monado` under `~/.cache/cobuild-monado`, run
//! headless (the null compositor on Mesa's lavapipe), with the **remote**
//! driver — a headset and two Valve Index controllers whose whole state a
//! test sends over TCP ([`Remote`]).
//!
//! [`Monado::start`] runs a service of its own (its own IPC folder, config and
//! port); dropping it kills the service. Not built: `None` with a note outside
//! CI, a failure in CI (`CI=true`), as for the other peers.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::speech::missing;

/// `COBUILD_MONADO`, or where scripts/setup-monado installs it.
pub fn install_dir() -> PathBuf {
    std::env::var_os("COBUILD_MONADO").map(PathBuf::from).unwrap_or_else(|| {
        std::env::var_os("XDG_CACHE_HOME")
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from(std::env::var_os("HOME").unwrap_or_default()).join(".cache"))
            .join("cobuild-monado")
    })
}

/// The runtime's manifest, for `XR_RUNTIME_JSON`.
pub fn manifest() -> PathBuf {
    install_dir().join("share/openxr/1/openxr_monado.json")
}

/// A running `monado-service` with the remote driver.
pub struct Monado {
    child: Child,
    /// The remote driver's TCP port on 127.0.0.1.
    pub port: u16,
    /// `XDG_RUNTIME_DIR` of the service: the app must be given the same one
    /// (the IPC socket is there).
    pub runtime_dir: PathBuf,
    /// The service's log (stdout and stderr).
    pub log: PathBuf,
    _dir: tempfile::TempDir,
}

impl Monado {
    /// Starts a service, its compositor on the Vulkan driver `icd` (a
    /// manifest, for `VK_ICD_FILENAMES`: the render tests' lavapipe), and
    /// connects to its remote driver, waiting (up to 30 s) until it listens. (The hub serves one connection at a time, and
    /// this is the one: a probe connection closed again leaves the next one
    /// refused while the hub notices.)
    pub fn start(icd: &str) -> Option<(Monado, Remote)> {
        let service = install_dir().join("bin/monado-service");
        if !service.is_file() || !manifest().is_file() {
            return missing(&format!(
                "no Monado at {} (scripts/setup-monado builds it)",
                install_dir().display()
            ));
        }
        // (Failing here is the test machine's fault, not a missing peer: a
        // panic, never a skip.)
        let dir = tempfile::tempdir().expect("a temporary folder");
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .expect("a free port")
            .port();
        let config = dir.path().join("config/monado");
        let runtime_dir = dir.path().join("run");
        std::fs::create_dir_all(&config).expect("Monado's config folder");
        std::fs::create_dir_all(&runtime_dir).expect("Monado's IPC folder");
        std::fs::write(
            config.join("config_v0.json"),
            format!(r#"{{"active": "remote", "remote": {{"version": 0, "port": {port}, "view_count": 2}}}}"#),
        )
        .expect("Monado's config");
        let log = dir.path().join("monado.log");
        let out = std::fs::File::create(&log).expect("Monado's log");
        let err = out.try_clone().expect("Monado's log");
        let child = Command::new(&service)
            .env("XDG_CONFIG_HOME", dir.path().join("config"))
            .env("XDG_RUNTIME_DIR", &runtime_dir)
            .env("XRT_COMPOSITOR_NULL", "1")
            .env("XRT_NO_STDIN", "1")
            .env("VK_ICD_FILENAMES", icd)
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .spawn()
            .unwrap_or_else(|e| panic!("{}: {e}", service.display()));
        let mut monado = Monado { child, port, runtime_dir, log, _dir: dir };
        let until = Instant::now() + Duration::from_secs(30);
        while Instant::now() < until {
            if let Ok(Some(status)) = monado.child.try_wait() {
                panic!("monado-service exited ({status}):\n{}", monado.log_text());
            }
            match Remote::connect(port) {
                Ok(remote) => return Some((monado, remote)),
                Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => {}
                Err(e) => panic!("Monado's remote driver on port {port}: {e}\n{}", monado.log_text()),
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        panic!("monado-service did not listen on port {port} in 30 s:\n{}", monado.log_text());
    }

    /// What the service has logged so far.
    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// The variables an OpenXR app needs to find this service.
    pub fn app_env(&self) -> Vec<(&'static str, std::ffi::OsString)> {
        vec![
            ("XR_RUNTIME_JSON", manifest().into()),
            ("XDG_RUNTIME_DIR", self.runtime_dir.clone().into()),
        ]
    }
}

impl Drop for Monado {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A pose in the tracking space (OpenXR: Y up, −Z ahead).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// x, y, z, w.
    pub orientation: [f32; 4],
    pub position: [f32; 3],
}

impl Default for Pose {
    fn default() -> Self {
        Pose { orientation: [0.0, 0.0, 0.0, 1.0], position: [0.0; 3] }
    }
}

impl Pose {
    pub fn at(position: [f32; 3]) -> Pose {
        Pose { position, ..Default::default() }
    }

    /// At `from`, its −Z (an aim pose's ray) towards `to`.
    pub fn looking(from: [f32; 3], to: [f32; 3]) -> Pose {
        let d = [to[0] - from[0], to[1] - from[1], to[2] - from[2]];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-6);
        let d = [d[0] / len, d[1] / len, d[2] / len];
        // The shortest rotation from −Z to d.
        let f = [0.0f32, 0.0, -1.0];
        let dot = f[0] * d[0] + f[1] * d[1] + f[2] * d[2];
        let cross = [f[1] * d[2] - f[2] * d[1], f[2] * d[0] - f[0] * d[2], f[0] * d[1] - f[1] * d[0]];
        let q = if dot < -0.9999 {
            [0.0, 1.0, 0.0, 0.0]
        } else {
            let w = 1.0 + dot;
            let n = (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2] + w * w).sqrt();
            [cross[0] / n, cross[1] / n, cross[2] / n, w / n]
        };
        Pose { orientation: q, position: from }
    }
}

/// One Index controller's state, as the remote driver takes it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Controller {
    /// Tracked: its poses valid, its inputs live.
    pub active: bool,
    /// The grip and aim pose (the remote driver gives both the same one).
    pub pose: Pose,
    pub trigger: f32,
    pub trigger_click: bool,
    pub squeeze: f32,
    pub a_click: bool,
    pub b_click: bool,
    pub thumbstick: [f32; 2],
}

/// The whole state the remote driver is sent: the head and both hands.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RemoteState {
    pub head: Pose,
    pub left: Controller,
    pub right: Controller,
}

/// `struct r_remote_data` (src/xrt/drivers/remote/r_interface.h): the
/// header, the head (two views and the centre), then the left and the right
/// controller, little-endian with C's padding.
pub const REMOTE_DATA_SIZE: usize = 376;
const CONTROLLER_SIZE: usize = 120;
const HEAD_SIZE: usize = 128;

fn put_pose(b: &mut Vec<u8>, p: &Pose) {
    for v in p.orientation.iter().chain(&p.position) {
        b.extend_from_slice(&v.to_le_bytes());
    }
}

fn put_f32s(b: &mut Vec<u8>, v: &[f32]) {
    for x in v {
        b.extend_from_slice(&x.to_le_bytes());
    }
}

impl Controller {
    fn encode(&self, b: &mut Vec<u8>) {
        let start = b.len();
        put_pose(b, &self.pose);
        put_f32s(b, &[0.0; 3]); // linear velocity
        put_f32s(b, &[0.0; 3]); // angular velocity
        put_f32s(b, &[0.0; 5]); // hand curl
        put_f32s(b, &[self.trigger, self.squeeze, 0.0]); // trigger, squeeze value, squeeze force
        put_f32s(b, &self.thumbstick);
        put_f32s(b, &[0.0]); // trackpad force
        put_f32s(b, &[0.0; 2]); // trackpad
        let flags = [
            false,             // hand_tracking_active
            self.active,       // active
            false,             // system_click
            false,             // system_touch
            self.a_click,      // a_click
            self.a_click,      // a_touch
            self.b_click,      // b_click
            self.b_click,      // b_touch
            self.trigger_click, // trigger_click
            self.trigger > 0.0, // trigger_touch
            false,             // thumbstick_click
            self.thumbstick != [0.0; 2], // thumbstick_touch
            false,             // trackpad_touch
            false,
            false,
            false,
        ];
        b.extend(flags.iter().map(|&f| f as u8));
        debug_assert_eq!(b.len() - start, CONTROLLER_SIZE);
    }
}

impl RemoteState {
    /// The bytes of `struct r_remote_data`.
    pub fn encode(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(REMOTE_DATA_SIZE);
        b.extend_from_slice(b"mndrmt3\0");
        // Per-view data, not used (per_view_data_valid is false).
        for _ in 0..2 {
            put_f32s(&mut b, &[-0.8, 0.8, 0.8, -0.8]); // fov: left, right, up, down
            put_pose(&mut b, &Pose::default());
            b.extend_from_slice(&[0; 4]);
        }
        put_pose(&mut b, &self.head);
        b.extend_from_slice(&[0; 4]); // per_view_data_valid, padding
        debug_assert_eq!(b.len(), 8 + HEAD_SIZE);
        self.left.encode(&mut b);
        self.right.encode(&mut b);
        assert_eq!(b.len(), REMOTE_DATA_SIZE);
        b
    }

    /// Monado's own starting state (r_hub.c): the head 1.6 m up, both hands
    /// tracked at 1.3 m, 0.5 m ahead.
    pub fn reset() -> RemoteState {
        let hand = |x| Controller { active: true, pose: Pose::at([x, 1.3, -0.5]), ..Default::default() };
        RemoteState { head: Pose::at([0.0, 1.6, 0.0]), left: hand(-0.2), right: hand(0.2) }
    }
}

/// A test's connection to Monado's remote driver: each state sent replaces
/// the devices' state.
pub struct Remote {
    stream: TcpStream,
}

impl Remote {
    /// Connects and reads the two states the hub sends first (its reset and
    /// its latest), which also checks the layout's size.
    pub fn connect(port: u16) -> std::io::Result<Remote> {
        let mut stream = TcpStream::connect(("127.0.0.1", port))?;
        stream.set_read_timeout(Some(Duration::from_secs(10)))?;
        stream.set_nodelay(true)?;
        let mut first = [0u8; 2 * REMOTE_DATA_SIZE];
        stream.read_exact(&mut first)?;
        if &first[..8] != b"mndrmt3\0" || &first[REMOTE_DATA_SIZE..REMOTE_DATA_SIZE + 8] != b"mndrmt3\0" {
            return Err(std::io::Error::other("Monado's remote driver sent an unknown header"));
        }
        // The hub's reset state is its own (r_hub.c): read where this layout
        // puts the head's and the hands' positions and the flags, it must be
        // that state, or the layout is not Monado's.
        let f = |at: usize| f32::from_le_bytes(first[at..at + 4].try_into().unwrap());
        let head_y = f(8 + 96 + 16 + 4);
        let left = [f(136 + 16), f(136 + 20), f(136 + 24)];
        let right_x = f(256 + 16);
        let left_active = first[136 + 105] == 1;
        let reset = RemoteState::reset();
        if head_y != reset.head.position[1]
            || left != reset.left.pose.position
            || right_x != reset.right.pose.position[0]
            || left_active != reset.left.active
        {
            return Err(std::io::Error::other(format!(
                "Monado's remote state is not laid out as expected: head y {head_y}, left {left:?}, right x {right_x}, left active {left_active}"
            )));
        }
        Ok(Remote { stream })
    }

    pub fn send(&mut self, state: &RemoteState) -> std::io::Result<()> {
        self.stream.write_all(&state.encode())
    }
}
