//! # cobuild_fake_openxr — a scripted OpenXR runtime for tests
//!
//! A headset and two controllers with no hardware: the OpenXR loader opens
//! this library through a runtime manifest (`XR_RUNTIME_JSON`, see
//! [`manifest`]), and it answers as a runtime does — instance, system,
//! `XR_KHR_vulkan_enable2` (the Vulkan instance and device made on the
//! driver the app's Vulkan loader finds, lavapipe in CI), session state
//! events, swapchains of real Vulkan images the app renders into, frame
//! timing, views, spaces, actions and haptics. What the controllers do comes
//! from the environment:
//!
//! - `FAKE_XR_RIGHT_AIM="ox,oy,oz>tx,ty,tz"`: the right aim pose, from `o`
//!   pointing at `t`, in the STAGE space (metres, y up).
//! - `FAKE_XR_SELECT="a-b"`: the right trigger held from frame `a` to `b`.
//! - `FAKE_XR_AWAY="a-b"`: the headset taken off from frame `a`, put back on
//!   at `b` (FOCUSED → VISIBLE → SYNCHRONIZED, and back).
//! - `FAKE_XR_PRESENCE_SENSOR=1`: the headset has a proximity sensor, as
//!   Quest, Pico and Vive Focus headsets do: `XR_EXT_user_presence` is offered,
//!   and where the app enabled it, taking the headset off leaves the session
//!   FOCUSED and sends `XrEventDataUserPresenceChangedEXT` instead.
//! - `FAKE_XR_EXIT=n`: the runtime ends the session at frame `n` (STOPPING;
//!   after `xrEndSession`, IDLE then EXITING).
//! - `FAKE_XR_PROFILE=…`: the interaction profile in the worker's hands
//!   (default `/interaction_profiles/khr/simple_controller`, as Monado's
//!   simulated controllers; `/interaction_profiles/ext/hand_interaction_ext`
//!   is tracked hands, where the "trigger" is a pinch).
//!
//! Actions work as a runtime's do: an action is active, and follows an input,
//! only through the bindings the app suggested for the current profile — the
//! right select input is that profile's control (`select/click`,
//! `trigger/value`, `pinch_ext/value` …), an aim space is the pose its
//! binding names, a haptic pulse reaches a hand only through a bound haptic
//! output. Float and stick actions are not scripted: they stay inactive.
//! `XR_EXT_hand_interaction` is offered; bindings for its profile
//! without the extension enabled are refused (`XR_ERROR_PATH_UNSUPPORTED`).
//! What it is told and does is written to stderr as `fake-openxr: …` lines
//! for the test to read.
// The runtime's entry points are the C ABI OpenXR defines; their safety
// contract is the OpenXR specification's, not one to restate per function.
#![allow(clippy::missing_safety_doc)]

use std::collections::{HashMap, VecDeque};
use std::ffi::{CStr, c_char, c_void};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

use ash::vk::{self, Handle as _};
use openxr_sys as xr;
use xr::Handle as _;

mod negotiation;
mod instance;
mod system;
mod vulkan;
mod session;
mod spaces;
mod frames;
mod actions;

use instance::*;
use system::*;
use vulkan::*;
use session::*;
use spaces::*;
use frames::*;
use actions::*;

/// A runtime manifest naming `library` (this crate's cdylib).
pub fn manifest(library: &std::path::Path) -> String {
    format!(
        r#"{{"file_format_version": "1.0.0", "runtime": {{"name": "Cobuild fake OpenXR", "library_path": "{}"}}}}"#,
        library.display()
    )
}

/// The cdylib's file name.
pub const LIBRARY: &str = "libcobuild_fake_openxr.so";

/// Where cargo put the cdylib for a test that depends on this crate: beside
/// the test's own executable, in `target/…/deps`.
pub fn built_library() -> std::path::PathBuf {
    let exe = std::env::current_exe().expect("the test's executable");
    exe.parent().expect("in a directory").join(LIBRARY)
}

fn log(line: impl AsRef<str>) {
    // One write: this library has a copy of std of its own, so its stderr
    // lock does not keep the app's log lines (tracing's, on other threads)
    // out of the middle of a line written in pieces by `eprintln!`.
    use std::io::Write;
    let line = format!("fake-openxr: {}\n", line.as_ref());
    let _ = std::io::stderr().write_all(line.as_bytes());
}

#[derive(Clone, Copy, Debug, Default)]
struct V3(f32, f32, f32);

impl V3 {
    fn sub(self, o: V3) -> V3 {
        V3(self.0 - o.0, self.1 - o.1, self.2 - o.2)
    }
    fn cross(self, o: V3) -> V3 {
        V3(
            self.1 * o.2 - self.2 * o.1,
            self.2 * o.0 - self.0 * o.2,
            self.0 * o.1 - self.1 * o.0,
        )
    }
    fn norm(self) -> V3 {
        let l = (self.0 * self.0 + self.1 * self.1 + self.2 * self.2)
            .sqrt()
            .max(1e-9);
        V3(self.0 / l, self.1 / l, self.2 / l)
    }
}

/// A pose at `o` whose −Z points at `t` (y up).
fn look(o: V3, t: V3) -> xr::Posef {
    let z = o.sub(t).norm(); // +Z points back
    let x = V3(0.0, 1.0, 0.0).cross(z).norm();
    let y = z.cross(x);
    // Rotation matrix columns x, y, z → quaternion.
    let (m00, m11, m22) = (x.0, y.1, z.2);
    let tr = m00 + m11 + m22;
    let (qx, qy, qz, qw) = if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        ((y.2 - z.1) / s, (z.0 - x.2) / s, (x.1 - y.0) / s, 0.25 * s)
    } else if m00 > m11 && m00 > m22 {
        let s = (1.0 + m00 - m11 - m22).sqrt() * 2.0;
        (0.25 * s, (y.0 + x.1) / s, (z.0 + x.2) / s, (y.2 - z.1) / s)
    } else if m11 > m22 {
        let s = (1.0 + m11 - m00 - m22).sqrt() * 2.0;
        ((y.0 + x.1) / s, 0.25 * s, (z.1 + y.2) / s, (z.0 - x.2) / s)
    } else {
        let s = (1.0 + m22 - m00 - m11).sqrt() * 2.0;
        ((z.0 + x.2) / s, (z.1 + y.2) / s, 0.25 * s, (x.1 - y.0) / s)
    };
    xr::Posef {
        orientation: xr::Quaternionf {
            x: qx,
            y: qy,
            z: qz,
            w: qw,
        },
        position: xr::Vector3f {
            x: o.0,
            y: o.1,
            z: o.2,
        },
    }
}

const IDENTITY: xr::Posef = xr::Posef {
    orientation: xr::Quaternionf {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    },
    position: xr::Vector3f {
        x: 0.0,
        y: 0.0,
        z: 0.0,
    },
};

const HEAD: V3 = V3(0.0, 1.6, 0.0);

struct Script {
    right_aim: xr::Posef,
    select: Option<(u64, u64)>,
    away: Option<(u64, u64)>,
    presence_sensor: bool,
    exit: Option<u64>,
    profile: String,
}

/// What `xrPollEvent` hands out next.
#[derive(Clone, Copy, Debug)]
enum Event {
    State(xr::SessionState),
    /// `XrEventDataUserPresenceChangedEXT`: the worker has the headset on.
    UserPresent(bool),
}

const SIMPLE_CONTROLLER: &str = "/interaction_profiles/khr/simple_controller";
const HAND_INTERACTION: &str = "/interaction_profiles/ext/hand_interaction_ext";

/// The right hand's select control on each profile's hardware.
fn select_input(profile: &str) -> &'static str {
    match profile {
        "/interaction_profiles/oculus/touch_controller" => "/user/hand/right/input/trigger/value",
        "/interaction_profiles/valve/index_controller" | "/interaction_profiles/htc/vive_controller" => {
            "/user/hand/right/input/trigger/click"
        }
        HAND_INTERACTION => "/user/hand/right/input/pinch_ext/value",
        _ => "/user/hand/right/input/select/click",
    }
}

fn range(v: &str) -> Option<(u64, u64)> {
    let (a, b) = v.split_once('-')?;
    Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
}

fn v3(v: &str) -> Option<V3> {
    let p: Vec<f32> = v.split(',').filter_map(|x| x.trim().parse().ok()).collect();
    (p.len() == 3).then(|| V3(p[0], p[1], p[2]))
}

impl Script {
    fn from_env() -> Script {
        let var = |k: &str| std::env::var(k).ok();
        let right_aim = var("FAKE_XR_RIGHT_AIM")
            .and_then(|v| {
                let (o, t) = v.split_once('>')?;
                Some(look(v3(o)?, v3(t)?))
            })
            .unwrap_or_else(|| look(V3(0.2, 1.3, -0.2), V3(0.2, 1.0, -3.0)));
        Script {
            right_aim,
            select: var("FAKE_XR_SELECT").and_then(|v| range(&v)),
            away: var("FAKE_XR_AWAY").and_then(|v| range(&v)),
            presence_sensor: var("FAKE_XR_PRESENCE_SENSOR").is_some_and(|v| v.trim() == "1"),
            exit: var("FAKE_XR_EXIT").and_then(|v| v.trim().parse().ok()),
            profile: var("FAKE_XR_PROFILE")
                .filter(|p| !p.trim().is_empty())
                .unwrap_or_else(|| SIMPLE_CONTROLLER.to_owned()),
        }
    }
}

enum Space {
    Reference(xr::ReferenceSpaceType),
    Action { action: u64, subaction: String },
}

struct Swapchain {
    images: Vec<vk::Image>,
    next: usize,
}

struct Vulkan {
    entry: ash::Entry,
    instance: Option<ash::Instance>,
    device: Option<ash::Device>,
    physical: vk::PhysicalDevice,
}

struct State {
    start: Instant,
    next: u64,
    paths: Vec<String>,
    actions: HashMap<u64, String>,
    /// What the app suggested: per profile, (action, binding path).
    bindings: HashMap<String, Vec<(u64, String)>>,
    extensions: Vec<String>,
    spaces: HashMap<u64, Space>,
    swapchains: HashMap<u64, Swapchain>,
    events: VecDeque<Event>,
    session: u64,
    running: bool,
    frame: u64,
    submitted: u64,
    script: Script,
    vk: Option<Vulkan>,
}

impl State {
    fn handle(&mut self) -> u64 {
        self.next += 1;
        self.next
    }
    fn path(&mut self, s: &str) -> u64 {
        match self.paths.iter().position(|p| p == s) {
            Some(i) => i as u64 + 1,
            None => {
                self.paths.push(s.to_owned());
                self.paths.len() as u64
            }
        }
    }
    fn path_str(&self, p: xr::Path) -> &str {
        let i = p.into_raw() as usize;
        if i == 0 {
            ""
        } else {
            self.paths.get(i - 1).map_or("", |s| s.as_str())
        }
    }
    fn now(&self) -> xr::Time {
        xr::Time::from_nanos(self.start.elapsed().as_nanos() as i64 + 1_000_000_000)
    }
    fn select_held(&self) -> bool {
        self.script
            .select
            .is_some_and(|(a, b)| (a..=b).contains(&self.frame))
    }
    /// The paths `action` is bound to on the current profile, for one hand
    /// (`subaction` a top-level path) or both (empty).
    fn bound<'a>(&'a self, action: u64, subaction: &'a str) -> impl Iterator<Item = &'a str> + 'a {
        self.bindings
            .get(&self.script.profile)
            .into_iter()
            .flatten()
            .filter(move |(a, path)| *a == action && (subaction.is_empty() || path.starts_with(subaction)))
            .map(|(_, path)| path.as_str())
    }
    /// Whether an input path is held now.
    fn held(&self, path: &str) -> bool {
        path == select_input(&self.script.profile) && self.select_held()
    }
    fn push(&mut self, states: &[xr::SessionState]) {
        self.events.extend(states.iter().copied().map(Event::State));
    }
    fn pose_of(&self, space: u64) -> xr::Posef {
        match self.spaces.get(&space) {
            Some(Space::Reference(xr::ReferenceSpaceType::VIEW)) => xr::Posef {
                position: xr::Vector3f {
                    x: HEAD.0,
                    y: HEAD.1,
                    z: HEAD.2,
                },
                ..IDENTITY
            },
            Some(Space::Action { action, subaction }) => {
                let pose = self.bound(*action, subaction).find(|p| p.ends_with("/pose"));
                match pose {
                    Some(p) if p.starts_with("/user/hand/left") => look(V3(-0.2, 1.2, -0.2), V3(-0.4, 0.0, -1.5)),
                    Some(_) => self.script.right_aim,
                    None => IDENTITY,
                }
            }
            _ => IDENTITY,
        }
    }
}

fn state() -> std::sync::MutexGuard<'static, State> {
    static S: OnceLock<Mutex<State>> = OnceLock::new();
    S.get_or_init(|| {
        Mutex::new(State {
            start: Instant::now(),
            next: 100,
            paths: Vec::new(),
            actions: HashMap::new(),
            bindings: HashMap::new(),
            extensions: Vec::new(),
            spaces: HashMap::new(),
            swapchains: HashMap::new(),
            events: VecDeque::new(),
            session: 0,
            running: false,
            frame: 0,
            submitted: 0,
            script: Script::from_env(),
            vk: None,
        })
    })
    .lock()
    .unwrap_or_else(|e| e.into_inner())
}

unsafe fn cstr<'a>(p: *const c_char) -> &'a str {
    if p.is_null() {
        return "";
    }
    unsafe { CStr::from_ptr(p) }.to_str().unwrap_or("")
}

fn write_cstr(dst: &mut [c_char], s: &str) {
    let n = s.len().min(dst.len() - 1);
    for (d, b) in dst.iter_mut().zip(s.bytes().take(n)) {
        *d = b as c_char;
    }
    dst[n] = 0;
}

/// The two-call idiom: `count` out, and `items` into `out` when it fits.
unsafe fn fill<T: Copy>(cap: u32, count: *mut u32, out: *mut T, items: &[T]) -> xr::Result {
    unsafe {
        *count = items.len() as u32;
        if cap == 0 || out.is_null() {
            return xr::Result::SUCCESS;
        }
        if (cap as usize) < items.len() {
            return xr::Result::ERROR_SIZE_INSUFFICIENT;
        }
        for (i, it) in items.iter().enumerate() {
            *out.add(i) = *it;
        }
    }
    xr::Result::SUCCESS
}

/// The two-call idiom for structs the app has typed (`ty` set): `count` out,
/// and `set` called on each of the first `n` of `out` when they fit.
unsafe fn fill_each<T>(
    cap: u32,
    count: *mut u32,
    out: *mut T,
    n: usize,
    mut set: impl FnMut(usize, &mut T),
) -> xr::Result {
    unsafe {
        *count = n as u32;
        if cap == 0 || out.is_null() {
            return xr::Result::SUCCESS;
        }
        if (cap as usize) < n {
            return xr::Result::ERROR_SIZE_INSUFFICIENT;
        }
        for i in 0..n {
            set(i, &mut *out.add(i));
        }
    }
    xr::Result::SUCCESS
}

/// A name into a fixed-size buffer of `size` the app passed.
unsafe fn write_name(buffer: *mut c_char, size: usize, name: &str) -> xr::Result {
    unsafe { write_cstr(std::slice::from_raw_parts_mut(buffer, size), name) };
    xr::Result::SUCCESS
}
