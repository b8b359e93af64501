//! The fake runtime through the real OpenXR loader (a manifest in
//! `XR_RUNTIME_JSON`): it negotiates, offers Vulkan, makes an instance, says
//! who it is, has a headset, keeps paths, and takes only the bindings a
//! runtime would.

#[test]
fn the_loader_opens_the_fake_runtime_and_it_answers() {
    let lib = cobuild_fake_openxr::built_library();
    assert!(lib.exists(), "{} was built", lib.display());
    let dir = tempfile::tempdir().unwrap();
    let manifest = dir.path().join("fake.json");
    std::fs::write(&manifest, cobuild_fake_openxr::manifest(&lib)).unwrap();
    // SAFETY: the only test in this binary; nothing else reads the environment.
    unsafe { std::env::set_var("XR_RUNTIME_JSON", &manifest) };
    let entry = match unsafe { openxr::Entry::load() } {
        Ok(e) => e,
        Err(e) if std::env::var_os("CI").is_none() => {
            eprintln!("SKIPPED: no OpenXR loader here ({e}); Debian: libopenxr-dev");
            return;
        }
        Err(e) => panic!("the OpenXR loader must be installed in CI: {e}"),
    };
    let exts = entry.enumerate_extensions().unwrap();
    assert!(exts.khr_vulkan_enable2);
    let mut want = openxr::ExtensionSet::default();
    want.khr_vulkan_enable2 = true;
    let instance = entry
        .create_instance(
            &openxr::ApplicationInfo {
                application_name: "fake test",
                ..Default::default()
            },
            &want,
            &[],
        )
        .unwrap();
    assert_eq!(
        instance.properties().unwrap().runtime_name,
        "Cobuild fake OpenXR"
    );
    let system = instance
        .system(openxr::FormFactor::HEAD_MOUNTED_DISPLAY)
        .unwrap();
    assert_eq!(
        instance.system_properties(system).unwrap().system_name,
        "Fake headset"
    );
    let p = instance.string_to_path("/user/hand/right").unwrap();
    assert_eq!(instance.path_to_string(p).unwrap(), "/user/hand/right");
    assert_eq!(instance.string_to_path("/user/hand/right").unwrap(), p);
    let views = instance
        .enumerate_view_configuration_views(system, openxr::ViewConfigurationType::PRIMARY_STEREO)
        .unwrap();
    assert_eq!(views.len(), 2);
    // Hands are offered as a runtime offers them: the extension is listed,
    // and bindings for its profile need it enabled (it is not, here); the
    // simple controller's are taken.
    assert!(exts.ext_hand_interaction);
    let set = instance.create_action_set("cobuild", "Cobuild", 0).unwrap();
    let select = set.create_action::<bool>("select", "Select", &[]).unwrap();
    let bind = |profile: &str, path: &str| {
        instance.suggest_interaction_profile_bindings(
            instance.string_to_path(profile).unwrap(),
            &[openxr::Binding::new(&select, instance.string_to_path(path).unwrap())],
        )
    };
    assert_eq!(
        bind(
            "/interaction_profiles/ext/hand_interaction_ext",
            "/user/hand/right/input/pinch_ext/value"
        ),
        Err(openxr::sys::Result::ERROR_PATH_UNSUPPORTED)
    );
    assert_eq!(
        bind(
            "/interaction_profiles/khr/simple_controller",
            "/user/hand/right/input/select/click"
        ),
        Ok(())
    );
}
