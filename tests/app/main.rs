//! The app's tests: command line and configuration, the site scene in a headless
//! Bevy app, start-up state from the journal, and a render smoke test of desktop
//! mode under Xvfb with software Vulkan.

mod cli_config;
mod eval;
mod render;
mod scene;
mod session;
mod startup;
