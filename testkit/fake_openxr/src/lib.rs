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
    eprintln!("fake-openxr: {}", line.as_ref());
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
    exit: Option<u64>,
    profile: String,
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
    events: VecDeque<xr::SessionState>,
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
        self.events.extend(states.iter().copied());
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

// ---- loader negotiation -------------------------------------------------

#[unsafe(no_mangle)]
pub unsafe extern "system" fn xrNegotiateLoaderRuntimeInterface(
    info: *const xr::NegotiateLoaderInfo,
    request: *mut xr::NegotiateRuntimeRequest,
) -> xr::Result {
    unsafe {
        if info.is_null() || request.is_null() {
            return xr::Result::ERROR_INITIALIZATION_FAILED;
        }
        let info = &*info;
        let request = &mut *request;
        request.runtime_interface_version = 1;
        request.runtime_api_version = info.max_api_version;
        request.get_instance_proc_addr = Some(get_instance_proc_addr);
    }
    xr::Result::SUCCESS
}

unsafe extern "system" fn unsupported() -> xr::Result {
    xr::Result::ERROR_FUNCTION_UNSUPPORTED
}

macro_rules! table {
    ($name:expr, $( $xr:literal => $f:ident ),* $(,)?) => {
        match $name {
            $( $xr => Some(unsafe { std::mem::transmute::<*const (), unsafe extern "system" fn()>($f as *const ()) }), )*
            _ => None,
        }
    };
}

unsafe extern "system" fn get_instance_proc_addr(
    _instance: xr::Instance,
    name: *const c_char,
    function: *mut Option<xr::pfn::VoidFunction>,
) -> xr::Result {
    let name = unsafe { cstr(name) };
    let f = table!(name,
        "xrGetInstanceProcAddr" => get_instance_proc_addr,
        "xrEnumerateInstanceExtensionProperties" => enumerate_instance_extension_properties,
        "xrEnumerateApiLayerProperties" => enumerate_api_layer_properties,
        "xrCreateInstance" => create_instance,
        "xrDestroyInstance" => ok1,
        "xrGetInstanceProperties" => get_instance_properties,
        "xrPollEvent" => poll_event,
        "xrResultToString" => result_to_string,
        "xrStructureTypeToString" => structure_type_to_string,
        "xrGetSystem" => get_system,
        "xrGetSystemProperties" => get_system_properties,
        "xrEnumerateEnvironmentBlendModes" => enumerate_environment_blend_modes,
        "xrCreateSession" => create_session,
        "xrDestroySession" => destroy_session,
        "xrEnumerateReferenceSpaces" => enumerate_reference_spaces,
        "xrCreateReferenceSpace" => create_reference_space,
        "xrGetReferenceSpaceBoundsRect" => get_reference_space_bounds_rect,
        "xrCreateActionSpace" => create_action_space,
        "xrLocateSpace" => locate_space,
        "xrDestroySpace" => destroy_space,
        "xrEnumerateViewConfigurations" => enumerate_view_configurations,
        "xrGetViewConfigurationProperties" => get_view_configuration_properties,
        "xrEnumerateViewConfigurationViews" => enumerate_view_configuration_views,
        "xrEnumerateSwapchainFormats" => enumerate_swapchain_formats,
        "xrCreateSwapchain" => create_swapchain,
        "xrDestroySwapchain" => ok1,
        "xrEnumerateSwapchainImages" => enumerate_swapchain_images,
        "xrAcquireSwapchainImage" => acquire_swapchain_image,
        "xrWaitSwapchainImage" => ok2,
        "xrReleaseSwapchainImage" => ok2,
        "xrBeginSession" => begin_session,
        "xrEndSession" => end_session,
        "xrRequestExitSession" => request_exit_session,
        "xrWaitFrame" => wait_frame,
        "xrBeginFrame" => ok2,
        "xrEndFrame" => end_frame,
        "xrLocateViews" => locate_views,
        "xrStringToPath" => string_to_path,
        "xrPathToString" => path_to_string,
        "xrCreateActionSet" => create_action_set,
        "xrDestroyActionSet" => ok1,
        "xrCreateAction" => create_action,
        "xrDestroyAction" => ok1,
        "xrSuggestInteractionProfileBindings" => suggest_interaction_profile_bindings,
        "xrAttachSessionActionSets" => attach_session_action_sets,
        "xrGetCurrentInteractionProfile" => get_current_interaction_profile,
        "xrGetActionStateBoolean" => get_action_state_boolean,
        "xrGetActionStateFloat" => get_action_state_float,
        "xrGetActionStateVector2f" => get_action_state_vector2f,
        "xrGetActionStatePose" => get_action_state_pose,
        "xrSyncActions" => ok2,
        "xrApplyHapticFeedback" => apply_haptic_feedback,
        "xrStopHapticFeedback" => ok2,
        "xrGetVulkanGraphicsRequirements2KHR" => get_vulkan_graphics_requirements2,
        "xrCreateVulkanInstanceKHR" => create_vulkan_instance,
        "xrGetVulkanGraphicsDevice2KHR" => get_vulkan_graphics_device2,
        "xrCreateVulkanDeviceKHR" => create_vulkan_device,
    );
    unsafe {
        *function = Some(f.unwrap_or_else(|| {
            std::mem::transmute::<*const (), unsafe extern "system" fn()>(unsupported as *const ())
        }));
    }
    xr::Result::SUCCESS
}

unsafe extern "system" fn ok1(_: u64) -> xr::Result {
    xr::Result::SUCCESS
}

unsafe extern "system" fn ok2(_: u64, _: *const c_void) -> xr::Result {
    xr::Result::SUCCESS
}

// ---- instance -----------------------------------------------------------

const EXTENSIONS: [(&str, u32); 2] = [("XR_KHR_vulkan_enable2", 2), ("XR_EXT_hand_interaction", 1)];

unsafe extern "system" fn enumerate_instance_extension_properties(
    _layer: *const c_char,
    cap: u32,
    count: *mut u32,
    out: *mut xr::ExtensionProperties,
) -> xr::Result {
    unsafe {
        fill_each(cap, count, out, EXTENSIONS.len(), |i, p| {
            write_cstr(&mut p.extension_name, EXTENSIONS[i].0);
            p.extension_version = EXTENSIONS[i].1;
        })
    }
}

unsafe extern "system" fn enumerate_api_layer_properties(
    _cap: u32,
    count: *mut u32,
    _out: *mut c_void,
) -> xr::Result {
    unsafe { *count = 0 };
    xr::Result::SUCCESS
}

unsafe extern "system" fn create_instance(
    info: *const xr::InstanceCreateInfo,
    instance: *mut xr::Instance,
) -> xr::Result {
    unsafe {
        let info = &*info;
        let mut enabled = Vec::new();
        for i in 0..info.enabled_extension_count as usize {
            let e = cstr(*info.enabled_extension_names.add(i));
            if !EXTENSIONS.iter().any(|(n, _)| *n == e) {
                log(format!("refused extension {e}"));
                return xr::Result::ERROR_EXTENSION_NOT_PRESENT;
            }
            enabled.push(e.to_owned());
        }
        enabled.sort();
        log(format!("extensions enabled: {}", enabled.join(" ")));
        state().extensions = enabled;
        let app = cstr(info.application_info.application_name.as_ptr());
        log(format!("instance for {app:?}"));
        *instance = xr::Instance::from_raw(1);
    }
    xr::Result::SUCCESS
}

unsafe extern "system" fn get_instance_properties(
    _instance: xr::Instance,
    props: *mut xr::InstanceProperties,
) -> xr::Result {
    unsafe {
        let p = &mut *props;
        p.runtime_version = xr::Version::new(0, 1, 0);
        write_cstr(&mut p.runtime_name, "Cobuild fake OpenXR");
    }
    xr::Result::SUCCESS
}

unsafe extern "system" fn result_to_string(
    _instance: xr::Instance,
    value: xr::Result,
    buffer: *mut c_char,
) -> xr::Result {
    unsafe { write_name(buffer, xr::MAX_RESULT_STRING_SIZE, &format!("XR_{value:?}")) }
}

unsafe extern "system" fn structure_type_to_string(
    _instance: xr::Instance,
    value: xr::StructureType,
    buffer: *mut c_char,
) -> xr::Result {
    unsafe {
        write_name(
            buffer,
            xr::MAX_STRUCTURE_NAME_SIZE,
            &format!("XR_TYPE_{value:?}"),
        )
    }
}

unsafe extern "system" fn poll_event(
    _instance: xr::Instance,
    buffer: *mut xr::EventDataBuffer,
) -> xr::Result {
    let mut s = state();
    let Some(next) = s.events.pop_front() else {
        return xr::Result::EVENT_UNAVAILABLE;
    };
    log(format!("session state {next:?}"));
    let event = xr::EventDataSessionStateChanged {
        ty: xr::EventDataSessionStateChanged::TYPE,
        next: std::ptr::null(),
        session: xr::Session::from_raw(s.session),
        state: next,
        time: s.now(),
    };
    unsafe { std::ptr::write(buffer as *mut xr::EventDataSessionStateChanged, event) };
    xr::Result::SUCCESS
}

// ---- system -------------------------------------------------------------

unsafe extern "system" fn get_system(
    _instance: xr::Instance,
    info: *const xr::SystemGetInfo,
    system: *mut xr::SystemId,
) -> xr::Result {
    unsafe {
        if (*info).form_factor != xr::FormFactor::HEAD_MOUNTED_DISPLAY {
            return xr::Result::ERROR_FORM_FACTOR_UNSUPPORTED;
        }
        *system = xr::SystemId::from_raw(1);
    }
    xr::Result::SUCCESS
}

unsafe extern "system" fn get_system_properties(
    _instance: xr::Instance,
    _system: xr::SystemId,
    props: *mut xr::SystemProperties,
) -> xr::Result {
    unsafe {
        let p = &mut *props;
        p.system_id = xr::SystemId::from_raw(1);
        p.vendor_id = 0xC0B;
        write_cstr(&mut p.system_name, "Fake headset");
        p.graphics_properties = xr::SystemGraphicsProperties {
            max_swapchain_image_height: 4096,
            max_swapchain_image_width: 4096,
            max_layer_count: 16,
        };
        p.tracking_properties = xr::SystemTrackingProperties {
            orientation_tracking: xr::TRUE,
            position_tracking: xr::TRUE,
        };
    }
    xr::Result::SUCCESS
}

unsafe extern "system" fn enumerate_environment_blend_modes(
    _instance: xr::Instance,
    _system: xr::SystemId,
    _view: xr::ViewConfigurationType,
    cap: u32,
    count: *mut u32,
    out: *mut xr::EnvironmentBlendMode,
) -> xr::Result {
    unsafe { fill(cap, count, out, &[xr::EnvironmentBlendMode::OPAQUE]) }
}

unsafe extern "system" fn enumerate_view_configurations(
    _instance: xr::Instance,
    _system: xr::SystemId,
    cap: u32,
    count: *mut u32,
    out: *mut xr::ViewConfigurationType,
) -> xr::Result {
    unsafe {
        fill(
            cap,
            count,
            out,
            &[xr::ViewConfigurationType::PRIMARY_STEREO],
        )
    }
}

unsafe extern "system" fn get_view_configuration_properties(
    _instance: xr::Instance,
    _system: xr::SystemId,
    view: xr::ViewConfigurationType,
    props: *mut xr::ViewConfigurationProperties,
) -> xr::Result {
    unsafe {
        (*props).view_configuration_type = view;
        (*props).fov_mutable = xr::FALSE;
    }
    xr::Result::SUCCESS
}

/// Small eyes: lavapipe renders every pixel on the CPU.
const EYE: (u32, u32) = (320, 240);

unsafe extern "system" fn enumerate_view_configuration_views(
    _instance: xr::Instance,
    _system: xr::SystemId,
    _view: xr::ViewConfigurationType,
    cap: u32,
    count: *mut u32,
    out: *mut xr::ViewConfigurationView,
) -> xr::Result {
    unsafe {
        fill_each(cap, count, out, 2, |_, v| {
            v.recommended_image_rect_width = EYE.0;
            v.recommended_image_rect_height = EYE.1;
            v.max_image_rect_width = 4096;
            v.max_image_rect_height = 4096;
            v.recommended_swapchain_sample_count = 1;
            v.max_swapchain_sample_count = 1;
        })
    }
}

// ---- Vulkan -------------------------------------------------------------

unsafe extern "system" fn get_vulkan_graphics_requirements2(
    _instance: xr::Instance,
    _system: xr::SystemId,
    reqs: *mut xr::GraphicsRequirementsVulkanKHR,
) -> xr::Result {
    unsafe {
        (*reqs).min_api_version_supported = xr::Version::new(1, 0, 0);
        (*reqs).max_api_version_supported = xr::Version::new(1, 3, 0);
    }
    xr::Result::SUCCESS
}

fn vulkan(s: &mut State) -> Result<&mut Vulkan, xr::Result> {
    if s.vk.is_none() {
        let entry = unsafe { ash::Entry::load() }.map_err(|e| {
            log(format!("no Vulkan loader: {e}"));
            xr::Result::ERROR_GRAPHICS_DEVICE_INVALID
        })?;
        s.vk = Some(Vulkan {
            entry,
            instance: None,
            device: None,
            physical: vk::PhysicalDevice::null(),
        });
    }
    Ok(s.vk.as_mut().unwrap())
}

/// A Vulkan object made for the app: its handle (or null) and the `VkResult`
/// written where the app asked, and kept when it was made. The OpenXR call
/// itself succeeds either way, as the extension says.
unsafe fn hand_back<T>(
    made: Result<T, vk::Result>,
    raw: impl Fn(&T) -> u64,
    out: *mut *const c_void,
    result: *mut xr::platform::VkResult,
    what: &str,
) -> Option<T> {
    unsafe {
        match made {
            Ok(t) => {
                *out = raw(&t) as _;
                *result = vk::Result::SUCCESS.as_raw();
                log(format!("Vulkan {what} made"));
                Some(t)
            }
            Err(e) => {
                *out = std::ptr::null();
                *result = e.as_raw();
                log(format!("Vulkan {what} failed: {e}"));
                None
            }
        }
    }
}

unsafe extern "system" fn create_vulkan_instance(
    _instance: xr::Instance,
    info: *const xr::VulkanInstanceCreateInfoKHR,
    out: *mut xr::platform::VkInstance,
    result: *mut xr::platform::VkResult,
) -> xr::Result {
    let mut s = state();
    let v = match vulkan(&mut s) {
        Ok(v) => v,
        Err(e) => return e,
    };
    unsafe {
        let create = &*((*info).vulkan_create_info as *const vk::InstanceCreateInfo);
        let made = v.entry.create_instance(create, None);
        v.instance = hand_back(made, |i| i.handle().as_raw(), out, result, "instance");
    }
    xr::Result::SUCCESS
}

unsafe extern "system" fn get_vulkan_graphics_device2(
    _instance: xr::Instance,
    info: *const xr::VulkanGraphicsDeviceGetInfoKHR,
    out: *mut xr::platform::VkPhysicalDevice,
) -> xr::Result {
    let mut s = state();
    let v = match vulkan(&mut s) {
        Ok(v) => v,
        Err(e) => return e,
    };
    unsafe {
        let handle = vk::Instance::from_raw((*info).vulkan_instance as u64);
        let instance = ash::Instance::load(v.entry.static_fn(), handle);
        let Some(first) = instance
            .enumerate_physical_devices()
            .ok()
            .and_then(|d| d.first().copied())
        else {
            log("no Vulkan device");
            return xr::Result::ERROR_GRAPHICS_DEVICE_INVALID;
        };
        let name = instance
            .get_physical_device_properties(first)
            .device_name_as_c_str()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        log(format!("Vulkan device {name}"));
        v.physical = first;
        if v.instance.is_none() {
            v.instance = Some(instance);
        }
        *out = first.as_raw() as _;
    }
    xr::Result::SUCCESS
}

unsafe extern "system" fn create_vulkan_device(
    _instance: xr::Instance,
    info: *const xr::VulkanDeviceCreateInfoKHR,
    out: *mut xr::platform::VkDevice,
    result: *mut xr::platform::VkResult,
) -> xr::Result {
    let mut s = state();
    let v = match vulkan(&mut s) {
        Ok(v) => v,
        Err(e) => return e,
    };
    let Some(instance) = v.instance.as_ref() else {
        return xr::Result::ERROR_CALL_ORDER_INVALID;
    };
    unsafe {
        let info = &*info;
        let physical = vk::PhysicalDevice::from_raw(info.vulkan_physical_device as u64);
        let create = &*(info.vulkan_create_info as *const vk::DeviceCreateInfo);
        let made = instance.create_device(physical, create, None);
        v.device = hand_back(made, |d| d.handle().as_raw(), out, result, "device");
    }
    xr::Result::SUCCESS
}

// ---- session ------------------------------------------------------------

unsafe extern "system" fn create_session(
    _instance: xr::Instance,
    info: *const xr::SessionCreateInfo,
    session: *mut xr::Session,
) -> xr::Result {
    let mut s = state();
    // The Vulkan binding, somewhere on the chain.
    let mut next = unsafe { (*info).next } as *const xr::BaseInStructure;
    let mut binding = None;
    while !next.is_null() {
        unsafe {
            if (*next).ty == xr::StructureType::GRAPHICS_BINDING_VULKAN_KHR {
                binding = Some(*(next as *const xr::GraphicsBindingVulkanKHR));
            }
            next = (*next).next;
        }
    }
    let Some(binding) = binding else {
        log("a session without a Vulkan binding");
        return xr::Result::ERROR_GRAPHICS_DEVICE_INVALID;
    };
    let v = match vulkan(&mut s) {
        Ok(v) => v,
        Err(e) => return e,
    };
    unsafe {
        let instance = ash::Instance::load(
            v.entry.static_fn(),
            vk::Instance::from_raw(binding.instance as u64),
        );
        let device = ash::Device::load(
            instance.fp_v1_0(),
            vk::Device::from_raw(binding.device as u64),
        );
        v.physical = vk::PhysicalDevice::from_raw(binding.physical_device as u64);
        v.instance = Some(instance);
        v.device = Some(device);
    }
    let h = s.handle();
    s.session = h;
    s.push(&[xr::SessionState::IDLE, xr::SessionState::READY]);
    log("session made");
    unsafe { *session = xr::Session::from_raw(h) };
    xr::Result::SUCCESS
}

unsafe extern "system" fn destroy_session(_session: xr::Session) -> xr::Result {
    let mut s = state();
    s.running = false;
    log("session destroyed");
    xr::Result::SUCCESS
}

unsafe extern "system" fn begin_session(
    _session: xr::Session,
    _info: *const xr::SessionBeginInfo,
) -> xr::Result {
    let mut s = state();
    s.running = true;
    s.push(&[
        xr::SessionState::SYNCHRONIZED,
        xr::SessionState::VISIBLE,
        xr::SessionState::FOCUSED,
    ]);
    log("session begun");
    xr::Result::SUCCESS
}

unsafe extern "system" fn end_session(_session: xr::Session) -> xr::Result {
    let mut s = state();
    s.running = false;
    s.push(&[xr::SessionState::IDLE, xr::SessionState::EXITING]);
    log("session ended");
    xr::Result::SUCCESS
}

unsafe extern "system" fn request_exit_session(_session: xr::Session) -> xr::Result {
    let mut s = state();
    if !s.running {
        return xr::Result::ERROR_SESSION_NOT_RUNNING;
    }
    s.push(&[xr::SessionState::STOPPING]);
    log("exit requested by the app");
    xr::Result::SUCCESS
}

// ---- spaces -------------------------------------------------------------

unsafe extern "system" fn enumerate_reference_spaces(
    _session: xr::Session,
    cap: u32,
    count: *mut u32,
    out: *mut xr::ReferenceSpaceType,
) -> xr::Result {
    use xr::ReferenceSpaceType as R;
    unsafe { fill(cap, count, out, &[R::VIEW, R::LOCAL, R::STAGE]) }
}

unsafe extern "system" fn create_reference_space(
    _session: xr::Session,
    info: *const xr::ReferenceSpaceCreateInfo,
    space: *mut xr::Space,
) -> xr::Result {
    let mut s = state();
    let h = s.handle();
    let ty = unsafe { (*info).reference_space_type };
    s.spaces.insert(h, Space::Reference(ty));
    unsafe { *space = xr::Space::from_raw(h) };
    xr::Result::SUCCESS
}

unsafe extern "system" fn get_reference_space_bounds_rect(
    _session: xr::Session,
    _ty: xr::ReferenceSpaceType,
    bounds: *mut xr::Extent2Df,
) -> xr::Result {
    unsafe {
        *bounds = xr::Extent2Df {
            width: 4.0,
            height: 4.0,
        }
    };
    xr::Result::SUCCESS
}

unsafe extern "system" fn create_action_space(
    _session: xr::Session,
    info: *const xr::ActionSpaceCreateInfo,
    space: *mut xr::Space,
) -> xr::Result {
    let mut s = state();
    let h = s.handle();
    let (action, sub) = unsafe { ((*info).action.into_raw(), (*info).subaction_path) };
    let subaction = s.path_str(sub).to_owned();
    s.spaces.insert(h, Space::Action { action, subaction });
    unsafe { *space = xr::Space::from_raw(h) };
    xr::Result::SUCCESS
}

unsafe extern "system" fn locate_space(
    space: xr::Space,
    _base: xr::Space,
    _time: xr::Time,
    location: *mut xr::SpaceLocation,
) -> xr::Result {
    let s = state();
    unsafe {
        let l = &mut *location;
        l.location_flags = xr::SpaceLocationFlags::ORIENTATION_VALID
            | xr::SpaceLocationFlags::POSITION_VALID
            | xr::SpaceLocationFlags::ORIENTATION_TRACKED
            | xr::SpaceLocationFlags::POSITION_TRACKED;
        l.pose = s.pose_of(space.into_raw());
        let next = l.next as *mut xr::SpaceVelocity;
        if !next.is_null() && (*next).ty == xr::StructureType::SPACE_VELOCITY {
            (*next).velocity_flags = xr::SpaceVelocityFlags::EMPTY;
        }
    }
    xr::Result::SUCCESS
}

unsafe extern "system" fn destroy_space(space: xr::Space) -> xr::Result {
    state().spaces.remove(&space.into_raw());
    xr::Result::SUCCESS
}

unsafe extern "system" fn locate_views(
    _session: xr::Session,
    _info: *const xr::ViewLocateInfo,
    view_state: *mut xr::ViewState,
    cap: u32,
    count: *mut u32,
    views: *mut xr::View,
) -> xr::Result {
    unsafe {
        (*view_state).view_state_flags = xr::ViewStateFlags::ORIENTATION_VALID
            | xr::ViewStateFlags::POSITION_VALID
            | xr::ViewStateFlags::ORIENTATION_TRACKED
            | xr::ViewStateFlags::POSITION_TRACKED;
        fill_each(cap, count, views, 2, |i, v| {
            let dx = if i == 0 { -0.032 } else { 0.032 };
            v.pose = xr::Posef {
                position: xr::Vector3f {
                    x: HEAD.0 + dx,
                    y: HEAD.1,
                    z: HEAD.2,
                },
                ..IDENTITY
            };
            v.fov = xr::Fovf {
                angle_left: -0.8,
                angle_right: 0.8,
                angle_up: 0.7,
                angle_down: -0.7,
            };
        })
    }
}

// ---- swapchains and frames ----------------------------------------------

unsafe extern "system" fn enumerate_swapchain_formats(
    _session: xr::Session,
    cap: u32,
    count: *mut u32,
    out: *mut i64,
) -> xr::Result {
    let formats = [
        vk::Format::R8G8B8A8_SRGB.as_raw() as i64,
        vk::Format::B8G8R8A8_SRGB.as_raw() as i64,
    ];
    unsafe { fill(cap, count, out, &formats) }
}

unsafe extern "system" fn create_swapchain(
    _session: xr::Session,
    info: *const xr::SwapchainCreateInfo,
    swapchain: *mut xr::Swapchain,
) -> xr::Result {
    let mut s = state();
    let info = unsafe { &*info };
    let Some(v) = s.vk.as_ref() else {
        return xr::Result::ERROR_CALL_ORDER_INVALID;
    };
    let (Some(instance), Some(device)) = (v.instance.as_ref(), v.device.as_ref()) else {
        return xr::Result::ERROR_CALL_ORDER_INVALID;
    };
    let mut images = Vec::new();
    for _ in 0..3 {
        let create = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(vk::Format::from_raw(info.format as i32))
            .extent(vk::Extent3D {
                width: info.width,
                height: info.height,
                depth: 1,
            })
            .mip_levels(info.mip_count.max(1))
            .array_layers(info.array_size.max(1))
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(
                vk::ImageUsageFlags::COLOR_ATTACHMENT
                    | vk::ImageUsageFlags::TRANSFER_DST
                    | vk::ImageUsageFlags::TRANSFER_SRC
                    | vk::ImageUsageFlags::SAMPLED,
            )
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        let made = unsafe {
            device.create_image(&create, None).and_then(|image| {
                let req = device.get_image_memory_requirements(image);
                let props = instance.get_physical_device_memory_properties(v.physical);
                let ty = (0..props.memory_type_count)
                    .find(|&i| {
                        req.memory_type_bits & (1 << i) != 0
                            && props.memory_types[i as usize]
                                .property_flags
                                .contains(vk::MemoryPropertyFlags::DEVICE_LOCAL)
                    })
                    .or_else(|| {
                        (0..props.memory_type_count).find(|&i| req.memory_type_bits & (1 << i) != 0)
                    })
                    .unwrap_or(0);
                let memory = device.allocate_memory(
                    &vk::MemoryAllocateInfo::default()
                        .allocation_size(req.size)
                        .memory_type_index(ty),
                    None,
                )?;
                device.bind_image_memory(image, memory, 0)?;
                Ok(image)
            })
        };
        match made {
            Ok(i) => images.push(i),
            Err(e) => {
                log(format!("swapchain image failed: {e}"));
                return xr::Result::ERROR_RUNTIME_FAILURE;
            }
        }
    }
    let h = s.handle();
    log(format!(
        "swapchain {}x{}, {} layers, format {}",
        info.width, info.height, info.array_size, info.format
    ));
    s.swapchains.insert(h, Swapchain { images, next: 0 });
    unsafe { *swapchain = xr::Swapchain::from_raw(h) };
    xr::Result::SUCCESS
}

unsafe extern "system" fn enumerate_swapchain_images(
    swapchain: xr::Swapchain,
    cap: u32,
    count: *mut u32,
    out: *mut xr::SwapchainImageBaseHeader,
) -> xr::Result {
    let s = state();
    let Some(sc) = s.swapchains.get(&swapchain.into_raw()) else {
        return xr::Result::ERROR_HANDLE_INVALID;
    };
    let out = out as *mut xr::SwapchainImageVulkanKHR;
    unsafe {
        fill_each(cap, count, out, sc.images.len(), |i, o| {
            o.image = sc.images[i].as_raw()
        })
    }
}

unsafe extern "system" fn acquire_swapchain_image(
    swapchain: xr::Swapchain,
    _info: *const c_void,
    index: *mut u32,
) -> xr::Result {
    let mut s = state();
    let Some(sc) = s.swapchains.get_mut(&swapchain.into_raw()) else {
        return xr::Result::ERROR_HANDLE_INVALID;
    };
    unsafe { *index = sc.next as u32 };
    sc.next = (sc.next + 1) % sc.images.len();
    xr::Result::SUCCESS
}

unsafe extern "system" fn wait_frame(
    _session: xr::Session,
    _info: *const c_void,
    frame: *mut xr::FrameState,
) -> xr::Result {
    std::thread::sleep(Duration::from_millis(5));
    let mut s = state();
    s.frame += 1;
    let f = s.frame;
    if let Some((a, b)) = s.script.away {
        use xr::SessionState as S;
        if f == a {
            log(format!("frame {f}: the headset is taken off"));
            s.push(&[S::VISIBLE, S::SYNCHRONIZED]);
        }
        if f == b {
            log(format!("frame {f}: the headset is put back on"));
            s.push(&[S::VISIBLE, S::FOCUSED]);
        }
    }
    if s.script.exit == Some(f) && s.running {
        log(format!("frame {f}: the runtime ends the session"));
        s.push(&[xr::SessionState::STOPPING]);
    }
    unsafe {
        let fs = &mut *frame;
        fs.predicted_display_time = s.now();
        fs.predicted_display_period = xr::Duration::from_nanos(11_111_111);
        fs.should_render = xr::TRUE;
    }
    xr::Result::SUCCESS
}

unsafe extern "system" fn end_frame(
    _session: xr::Session,
    info: *const xr::FrameEndInfo,
) -> xr::Result {
    let mut s = state();
    s.submitted += 1;
    let layers = unsafe { (*info).layer_count };
    if s.submitted == 1 || s.submitted % 50 == 0 {
        log(format!(
            "frame {} submitted with {layers} layer(s) (frame {})",
            s.submitted, s.frame
        ));
    }
    xr::Result::SUCCESS
}

// ---- paths and actions --------------------------------------------------

unsafe extern "system" fn string_to_path(
    _instance: xr::Instance,
    string: *const c_char,
    path: *mut xr::Path,
) -> xr::Result {
    let p = unsafe { cstr(string) }.to_owned();
    if !p.starts_with('/') {
        return xr::Result::ERROR_PATH_FORMAT_INVALID;
    }
    let h = state().path(&p);
    unsafe { *path = xr::Path::from_raw(h) };
    xr::Result::SUCCESS
}

unsafe extern "system" fn path_to_string(
    _instance: xr::Instance,
    path: xr::Path,
    cap: u32,
    count: *mut u32,
    buffer: *mut c_char,
) -> xr::Result {
    let s = state();
    let p = s.path_str(path).to_owned();
    let bytes: Vec<c_char> = p.bytes().map(|b| b as c_char).chain([0]).collect();
    unsafe { fill(cap, count, buffer, &bytes) }
}

unsafe extern "system" fn create_action_set(
    _instance: xr::Instance,
    _info: *const c_void,
    set: *mut xr::ActionSet,
) -> xr::Result {
    let h = state().handle();
    unsafe { *set = xr::ActionSet::from_raw(h) };
    xr::Result::SUCCESS
}

unsafe extern "system" fn create_action(
    _set: xr::ActionSet,
    info: *const xr::ActionCreateInfo,
    action: *mut xr::Action,
) -> xr::Result {
    let mut s = state();
    let h = s.handle();
    let name = unsafe { cstr((*info).action_name.as_ptr()) }.to_owned();
    s.actions.insert(h, name);
    unsafe { *action = xr::Action::from_raw(h) };
    xr::Result::SUCCESS
}

unsafe extern "system" fn suggest_interaction_profile_bindings(
    _instance: xr::Instance,
    suggested: *const xr::InteractionProfileSuggestedBinding,
) -> xr::Result {
    let mut s = state();
    let sb = unsafe { &*suggested };
    let profile = s.path_str(sb.interaction_profile).to_owned();
    if profile == HAND_INTERACTION && !s.extensions.iter().any(|e| e == "XR_EXT_hand_interaction") {
        log(format!("refused bindings for {profile}: XR_EXT_hand_interaction is not enabled"));
        return xr::Result::ERROR_PATH_UNSUPPORTED;
    }
    let bindings = unsafe {
        std::slice::from_raw_parts(sb.suggested_bindings, sb.count_suggested_bindings as usize)
    };
    let table: Vec<(u64, String)> = bindings
        .iter()
        .map(|b| (b.action.into_raw(), s.path_str(b.binding).to_owned()))
        .collect();
    let mut pairs: Vec<String> = bindings
        .iter()
        .map(|b| {
            format!(
                "{}={}",
                s.actions
                    .get(&b.action.into_raw())
                    .map_or("?", |n| n.as_str()),
                s.path_str(b.binding)
            )
        })
        .collect();
    pairs.sort();
    log(format!(
        "{} bindings for {profile}: {}",
        bindings.len(),
        pairs.join(" ")
    ));
    // A later suggestion for a profile replaces the earlier, as the spec says.
    s.bindings.insert(profile, table);
    xr::Result::SUCCESS
}

unsafe extern "system" fn attach_session_action_sets(
    _session: xr::Session,
    info: *const xr::SessionActionSetsAttachInfo,
) -> xr::Result {
    log(format!("{} action set(s) attached", unsafe {
        (*info).count_action_sets
    }));
    xr::Result::SUCCESS
}

unsafe extern "system" fn get_current_interaction_profile(
    _session: xr::Session,
    _top: xr::Path,
    out: *mut xr::InteractionProfileState,
) -> xr::Result {
    let mut s = state();
    let profile = s.script.profile.clone();
    let p = s.path(&profile);
    unsafe { (*out).interaction_profile = xr::Path::from_raw(p) };
    xr::Result::SUCCESS
}

/// The action asked about and its hand (empty: both).
fn action_of(s: &State, info: *const xr::ActionStateGetInfo) -> (u64, String) {
    let info = unsafe { &*info };
    (info.action.into_raw(), s.path_str(info.subaction_path).to_owned())
}

unsafe extern "system" fn get_action_state_boolean(
    _session: xr::Session,
    info: *const xr::ActionStateGetInfo,
    out: *mut xr::ActionStateBoolean,
) -> xr::Result {
    let s = state();
    let (action, sub) = action_of(&s, info);
    let active = s.bound(action, &sub).next().is_some();
    let on = s.bound(action, &sub).any(|p| s.held(p));
    unsafe {
        let o = &mut *out;
        o.current_state = on.into();
        o.changed_since_last_sync = xr::FALSE;
        o.last_change_time = s.now();
        o.is_active = active.into();
    }
    xr::Result::SUCCESS
}

unsafe extern "system" fn get_action_state_float(
    _session: xr::Session,
    _info: *const xr::ActionStateGetInfo,
    out: *mut xr::ActionStateFloat,
) -> xr::Result {
    unsafe {
        (*out).current_state = 0.0;
        (*out).is_active = xr::FALSE;
    }
    xr::Result::SUCCESS
}

unsafe extern "system" fn get_action_state_vector2f(
    _session: xr::Session,
    _info: *const xr::ActionStateGetInfo,
    out: *mut xr::ActionStateVector2f,
) -> xr::Result {
    unsafe {
        (*out).current_state = xr::Vector2f { x: 0.0, y: 0.0 };
        (*out).is_active = xr::FALSE;
    }
    xr::Result::SUCCESS
}

unsafe extern "system" fn get_action_state_pose(
    _session: xr::Session,
    info: *const xr::ActionStateGetInfo,
    out: *mut xr::ActionStatePose,
) -> xr::Result {
    let s = state();
    let (action, sub) = action_of(&s, info);
    let active = s.bound(action, &sub).any(|p| p.ends_with("/pose"));
    unsafe { (*out).is_active = active.into() };
    xr::Result::SUCCESS
}

unsafe extern "system" fn apply_haptic_feedback(
    _session: xr::Session,
    info: *const xr::HapticActionInfo,
    feedback: *const xr::HapticBaseHeader,
) -> xr::Result {
    let s = state();
    let hand = s.path_str(unsafe { (*info).subaction_path }).to_owned();
    let action = unsafe { (*info).action.into_raw() };
    if !s.bound(action, &hand).any(|p| p.contains("/output/haptic")) {
        // Nothing to vibrate on this profile (tracked hands).
        return xr::Result::SUCCESS;
    }
    unsafe {
        if (*feedback).ty == xr::StructureType::HAPTIC_VIBRATION {
            let v = &*(feedback as *const xr::HapticVibration);
            log(format!(
                "haptic {hand} amplitude {:.2} for {} ms (frame {})",
                v.amplitude,
                v.duration.as_nanos() / 1_000_000,
                s.frame
            ));
        }
    }
    xr::Result::SUCCESS
}
