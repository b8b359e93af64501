//! A real language-model server for the dialogue tests: llama.cpp's
//! `llama-server` (OpenAI-compatible) with SmolLM2-135M-Instruct, both set up
//! once by `scripts/setup-llama-server` under `~/.cache/cobuild-llama`.
//!
//! [`LlamaServer::start`] runs one on a free port of 127.0.0.1 and waits until
//! its model is loaded; dropping it kills the process. Missing binary or model:
//! `None` with a note outside CI, a failure in CI (`CI=true`), as for the
//! other peers. One runs at a time in a test process: llama.cpp's worker
//! threads wait for each other spinning, so two servers answering at once on
//! two cores each take many times as long as one after the other; a second
//! `start` waits until the first server is dropped.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use crate::speech::missing;

fn cache() -> PathBuf {
    std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(std::env::var_os("HOME").unwrap_or_default()).join(".cache"))
        .join("cobuild-llama")
}

/// `COBUILD_LLAMA_SERVER`, or where scripts/setup-llama-server builds it.
pub fn server_binary() -> PathBuf {
    std::env::var_os("COBUILD_LLAMA_SERVER")
        .map(PathBuf::from)
        .unwrap_or_else(|| cache().join("bin/llama-server"))
}

/// `COBUILD_LLAMA_MODEL`, or the SmolLM2 GGUF scripts/setup-llama-server fetches.
pub fn model_file() -> PathBuf {
    std::env::var_os("COBUILD_LLAMA_MODEL")
        .map(PathBuf::from)
        .unwrap_or_else(|| cache().join("models/SmolLM2-135M-Instruct.Q4_1.gguf"))
}

/// Held by the one [`LlamaServer`] of a test process that runs.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// A running `llama-server`.
pub struct LlamaServer {
    child: Child,
    pub port: u16,
    /// Its log (stdout and stderr), kept for failure messages.
    pub log: PathBuf,
    /// Released after the process is killed ([`ONE_AT_A_TIME`]).
    _alone: MutexGuard<'static, ()>,
}

impl LlamaServer {
    /// Starts one with the tool-call templates on (`--jinja`) and waits (up to
    /// two minutes) until `/health` says the model is loaded.
    pub fn start() -> Option<LlamaServer> {
        Self::start_with(&["--jinja"])
    }

    /// Starts one with these extra arguments.
    pub fn start_with(extra: &[&str]) -> Option<LlamaServer> {
        let bin = server_binary();
        let model = model_file();
        if !bin.is_file() {
            return missing(&format!("no llama-server at {}", bin.display()));
        }
        if !model.is_file() {
            return missing(&format!("no model at {}", model.display()));
        }
        let alone = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .ok()?
            .local_addr()
            .ok()?
            .port();
        let log = std::env::temp_dir().join(format!("cobuild-llama-{}-{port}.log", std::process::id()));
        let out = std::fs::File::create(&log).ok()?;
        let err = out.try_clone().ok()?;
        let child = Command::new(&bin)
            .arg("-m")
            .arg(&model)
            .args(["--host", "127.0.0.1", "--port", &port.to_string()])
            // One slot, a context for Cobuild's prompt and a conversation, two
            // threads (the machines have two cores), the prompt cache kept.
            .args(["-np", "1", "-c", "4096", "-t", "2", "--no-webui"])
            .args(extra)
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .spawn()
            .unwrap_or_else(|e| panic!("start {}: {e}", bin.display()));
        let mut server = LlamaServer { child, port, log, _alone: alone };
        let t0 = Instant::now();
        loop {
            if let Some((200, _)) = server.get("/health") {
                return Some(server);
            }
            if let Ok(Some(status)) = server.child.try_wait() {
                panic!("llama-server exited with {status}:\n{}", server.log_text());
            }
            if t0.elapsed() > Duration::from_secs(120) {
                panic!("llama-server did not load its model in 120 s:\n{}", server.log_text());
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// The OpenAI-compatible base URL.
    pub fn base_url(&self) -> String {
        format!("http://127.0.0.1:{}/v1", self.port)
    }

    /// A plain `GET`: status and body, `None` when nothing answers.
    pub fn get(&self, path: &str) -> Option<(u16, String)> {
        let mut s = TcpStream::connect(("127.0.0.1", self.port)).ok()?;
        s.set_read_timeout(Some(Duration::from_secs(10))).ok();
        write!(s, "GET {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n").ok()?;
        let mut text = String::new();
        s.read_to_string(&mut text).ok()?;
        let status = text.split_whitespace().nth(1)?.parse().ok()?;
        let body = text.split_once("\r\n\r\n").map(|(_, b)| b.to_owned()).unwrap_or_default();
        Some((status, body))
    }

    /// Ends the server at once, as a crash would (SIGKILL).
    pub fn kill(&mut self) {
        self.child.kill().ok();
        self.child.wait().ok();
    }

    pub fn log_text(&self) -> String {
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(40)..].join("\n")
    }
}

impl Drop for LlamaServer {
    fn drop(&mut self) {
        self.kill();
        std::fs::remove_file(&self.log).ok();
    }
}
