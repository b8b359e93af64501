//! `--llm local`: the app starts a language-model server of its own —
//! llama.cpp's `llama-server` with a GGUF model, both from `[dialogue.local]`
//! (by default what `scripts/setup-llama-server` puts under
//! `~/.cache/cobuild-llama`) — on a free port of 127.0.0.1, waits until the
//! model is loaded (saying so while it waits), and talks to it as any
//! OpenAI-compatible server. The server is stopped with the app.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

/// `[dialogue.local]`: the server the app starts for `--llm local`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LocalLlmConfig {
    /// `llama-server`; `None`: `<cache>/cobuild-llama/bin/llama-server`.
    pub server: Option<PathBuf>,
    /// A GGUF model with a chat template; `None`: SmolLM2-135M-Instruct where
    /// scripts/setup-llama-server fetches it.
    pub model: Option<PathBuf>,
    /// More arguments for the server (after the model, host and port).
    pub args: Vec<String>,
    /// How long the model may take to load, in seconds.
    pub ready_timeout_s: f64,
}

impl Default for LocalLlmConfig {
    fn default() -> Self {
        LocalLlmConfig {
            server: None,
            model: None,
            // Tool calls through the model's own template; one slot with a
            // context for Cobuild's prompt and a conversation; two threads.
            args: ["--jinja", "-np", "1", "-c", "4096", "-t", "2", "--no-webui"].map(String::from).to_vec(),
            ready_timeout_s: 120.0,
        }
    }
}

/// Where scripts/setup-llama-server puts the server and the model.
fn cache() -> PathBuf {
    crate::config::cache_dir().join("cobuild-llama")
}

impl LocalLlmConfig {
    pub fn server(&self) -> PathBuf {
        self.server.clone().unwrap_or_else(|| cache().join("bin/llama-server"))
    }

    pub fn model(&self) -> PathBuf {
        self.model.clone().unwrap_or_else(|| cache().join("models/SmolLM2-135M-Instruct.Q4_1.gguf"))
    }
}

/// Why the local server could not be had.
#[derive(Debug, thiserror::Error)]
pub enum LocalLlmError {
    #[error("--llm local: no llama-server at {0} (scripts/setup-llama-server builds one; or set dialogue.local.server)")]
    NoServer(PathBuf),
    #[error("--llm local: no model at {0} (scripts/setup-llama-server fetches one; or set dialogue.local.model)")]
    NoModel(PathBuf),
    #[error("--llm local: cannot start {path}: {source}")]
    Spawn {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("--llm local: llama-server exited ({status}) before its model was loaded; its last lines:\n{log}")]
    Exited { status: std::process::ExitStatus, log: String },
    #[error("--llm local: llama-server did not load {model} in {secs:.0} s (dialogue.local.ready_timeout_s); its last lines:\n{log}")]
    TimedOut { model: PathBuf, secs: f64, log: String },
}

/// A running server of the app's own; stopped when dropped.
#[derive(bevy::prelude::Resource)]
pub struct LocalLlm {
    child: Child,
    pub port: u16,
    log: PathBuf,
}

impl LocalLlm {
    /// Starts the server and waits until it has loaded its model, with a
    /// line on stderr every ten seconds while it loads.
    pub fn start(config: &LocalLlmConfig) -> Result<LocalLlm, LocalLlmError> {
        let server = config.server();
        let model = config.model();
        if !server.is_file() {
            return Err(LocalLlmError::NoServer(server));
        }
        if !model.is_file() {
            return Err(LocalLlmError::NoModel(model));
        }
        let spawn = |source| LocalLlmError::Spawn { path: server.clone(), source };
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map_err(spawn)?
            .port();
        let log = std::env::temp_dir().join(format!("cobuild-llama-server-{}-{port}.log", std::process::id()));
        let out = std::fs::File::create(&log).map_err(spawn)?;
        let err = out.try_clone().map_err(spawn)?;
        let child = Command::new(&server)
            .arg("-m")
            .arg(&model)
            .args(["--host", "127.0.0.1", "--port", &port.to_string()])
            .args(&config.args)
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .spawn()
            .map_err(spawn)?;
        let mut llm = LocalLlm { child, port, log };
        eprintln!(
            "cobuild: starting llama-server (pid {}) with {} on 127.0.0.1:{port}",
            llm.child.id(),
            model.display()
        );
        let started = Instant::now();
        let limit = Duration::from_secs_f64(config.ready_timeout_s.max(1.0));
        let mut said = Instant::now();
        loop {
            if let Ok(Some(status)) = llm.child.try_wait() {
                return Err(LocalLlmError::Exited { status, log: llm.log_tail() });
            }
            if llm.healthy() {
                eprintln!("cobuild: the local model is loaded ({:.1} s)", started.elapsed().as_secs_f64());
                return Ok(llm);
            }
            if started.elapsed() > limit {
                return Err(LocalLlmError::TimedOut { model, secs: limit.as_secs_f64(), log: llm.log_tail() });
            }
            if said.elapsed() > Duration::from_secs(10) {
                eprintln!("cobuild: loading the local model… {:.0} s", started.elapsed().as_secs_f64());
                said = Instant::now();
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// The OpenAI-compatible API's base URL.
    pub fn base_url(&self) -> String {
        format!("http://127.0.0.1:{}/v1", self.port)
    }

    /// `/health` answers 200 (the model is loaded; 503 while loading).
    fn healthy(&self) -> bool {
        let Ok(mut s) = TcpStream::connect_timeout(&([127, 0, 0, 1], self.port).into(), Duration::from_millis(500))
        else {
            return false;
        };
        let _ = s.set_read_timeout(Some(Duration::from_secs(2)));
        if s.write_all(b"GET /health HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n").is_err() {
            return false;
        }
        let mut head = [0u8; 12];
        s.read_exact(&mut head).is_ok() && head.starts_with(b"HTTP/1.") && &head[9..12] == b"200"
    }

    /// The last lines of the server's log, for an error.
    fn log_tail(&self) -> String {
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(12)..].join("\n")
    }
}

impl Drop for LocalLlm {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_file(&self.log);
    }
}
