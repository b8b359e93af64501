//! The LLM backend: any OpenAI-compatible Chat Completions server (OpenAI,
//! Ollama, llama.cpp's server, vLLM, LM Studio) over HTTP, blocking, meant to run
//! on a worker thread.
//!
//! - Streaming (server-sent events), each text delta handed to a callback as it
//!   comes, so the chat can show the reply token by token.
//! - A structured proposal per turn through a `propose_task` tool call; servers
//!   that refuse tools get the same request again without them, and the model is
//!   asked to end its answer with a `PROPOSAL {…}` line instead.
//! - A bound on the answer (`max_tokens`); a whole-turn deadline (`timeout_s`,
//!   retries included) and, apart from it, a limit on silence (`stall_timeout_s`:
//!   before the first byte and between two pieces of a stream), each with its
//!   own message. A CPU model may take seconds for its first token.
//! - Retries with exponential backoff on 429/5xx and dropped connections,
//!   honouring `Retry-After`, never on 400/401/403/404 or an exhausted quota,
//!   and never past the deadline.
//! - Tools refused in any of the ways servers refuse them (400 or 500 naming
//!   tools, as `llama-server` without `--jinja` does), or reported missing by the
//!   server's capabilities (`GET /props`, llama.cpp's `chat_template_caps`): the
//!   text fallback from then on.
//! - Messages merged so that user and assistant alternate (chat templates of
//!   many open models refuse two assistant turns in a row).
//! - Error bodies as an object (`{"error": {"message": …}}`), a string
//!   (`{"error": "…"}`) or plain text, turned into one plain sentence.
//!
//! The API key comes from the environment (`OPENAI_API_KEY` or the configured
//! variable) or the configuration, is held in a [`Secret`] that never prints, and
//! is sent only in the `Authorization` header.

use std::io::{BufRead, BufReader};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

/// A value that must never be logged or written: prints as `[redacted]`.
#[derive(Clone, PartialEq, Eq)]
pub struct Secret(String);

impl Secret {
    pub fn new(s: impl Into<String>) -> Self {
        Secret(s.into())
    }

    /// The value itself, for the one place that sends it.
    pub fn expose(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Debug for Secret {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("[redacted]")
    }
}

impl std::fmt::Display for Secret {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("[redacted]")
    }
}

/// How to reach the model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LlmSettings {
    /// e.g. `https://api.openai.com/v1`, `http://localhost:11434/v1` (Ollama).
    pub base_url: String,
    pub model: String,
    pub temperature: f32,
    /// The environment variable that holds the API key.
    pub api_key_env: String,
    /// Whole-turn limit, seconds: from sending the message to the last word of
    /// the answer, retries included.
    pub timeout_s: f32,
    /// The longest the server may stay silent, seconds: before the first byte
    /// of its answer (a CPU model reads the prompt first) and between two pieces
    /// of a streamed answer.
    pub stall_timeout_s: f32,
    pub connect_timeout_s: f32,
    /// The most tokens the model may generate for one answer (`max_tokens`): a
    /// restatement and its tool call take well under a hundred; a model that
    /// rambles is cut off here.
    pub max_tokens: u32,
    /// Retries after the first try, for errors worth retrying.
    pub max_retries: u32,
    /// First backoff, seconds; doubles each retry.
    pub backoff_s: f32,
    /// Longest wait a `Retry-After` may ask for, seconds.
    pub max_retry_after_s: f32,
    pub stream: bool,
    /// Ask for a `propose_task` tool call (falls back by itself if refused or
    /// if the server says its template can't do tools); `false`: always the
    /// text fallback.
    pub tools: bool,
    /// In the text fallback, ask for the answer as JSON in a schema
    /// (`response_format`, as OpenAI, llama.cpp's server and Ollama take it),
    /// so that it always parses; `false`, or a server that refuses it: the
    /// `PROPOSAL {…}` line.
    pub structured: bool,
}

impl Default for LlmSettings {
    fn default() -> Self {
        LlmSettings {
            base_url: "https://api.openai.com/v1".into(),
            model: "gpt-4o".into(),
            temperature: 0.0,
            api_key_env: "OPENAI_API_KEY".into(),
            timeout_s: 120.0,
            stall_timeout_s: 45.0,
            connect_timeout_s: 10.0,
            max_tokens: 400,
            max_retries: 3,
            backoff_s: 0.5,
            max_retry_after_s: 30.0,
            stream: true,
            tools: true,
            structured: true,
        }
    }
}

/// What a model's `propose_task` call says it understood.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProposeCall {
    /// `instruct`, `confirm`, `deny`, `clarify` or `other`.
    #[serde(default)]
    pub intent: String,
    #[serde(default, deserialize_with = "id_or_null")]
    pub target: Option<String>,
    #[serde(default, deserialize_with = "id_or_null")]
    pub destination: Option<String>,
    /// A sequence's steps, in order (`propose_sequence`, or `steps` in the
    /// text fallback's line).
    #[serde(default)]
    pub steps: Vec<StepCall>,
}

/// One step of a `propose_sequence` call.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StepCall {
    #[serde(default, deserialize_with = "id_or_null")]
    pub target: Option<String>,
    #[serde(default, deserialize_with = "id_or_null")]
    pub destination: Option<String>,
}

/// IDs as strings or numbers; empty or null is none.
fn id_or_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<String>, D::Error> {
    let v = Value::deserialize(d)?;
    Ok(match v {
        Value::String(s) if !s.trim().is_empty() && s != "null" => Some(s.trim().to_owned()),
        Value::Number(n) => Some(n.to_string()),
        _ => None,
    })
}

/// A model's answer for one turn.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LlmReply {
    pub text: String,
    pub call: Option<ProposeCall>,
    /// Calls of the caller's read-only tools, to run and answer.
    pub queries: Vec<ToolQuery>,
    /// The server stopped the answer at `max_tokens` (`finish_reason: length`).
    pub truncated: bool,
}

/// What went wrong, in words a worker can act on.
#[derive(Debug, thiserror::Error)]
pub enum LlmError {
    #[error("no API key: set {var} (or `api_key` in the configuration)")]
    NoKey { var: String },
    #[error("can't reach the language model at {url}: {detail}")]
    Connect { url: String, detail: String },
    #[error("the language model at {url} did not finish its answer within {seconds} s")]
    Timeout { url: String, seconds: f32 },
    #[error("the language model at {url} went silent for {seconds} s {}", silent_when(.midway))]
    Stalled {
        url: String,
        seconds: f32,
        /// Part of the answer had come.
        midway: bool,
    },
    #[error("the language model's answer ran past its limit of {max_tokens} tokens without saying which task it meant")]
    TooLong { max_tokens: u32 },
    #[error("the language model server rejected the API key ({status}): {message}")]
    Auth { status: u16, message: String },
    #[error("the language model account is out of quota: {message}")]
    Quota { message: String },
    #[error(
        "the language model server is busy ({status}) and still was after {tries} tries: {message}"
    )]
    Busy {
        status: u16,
        tries: u32,
        message: String,
    },
    #[error("the language model server refused the request ({status}): {message}")]
    Rejected { status: u16, message: String },
    #[error("the language model's answer broke off before it was complete: {detail}")]
    Interrupted { detail: String },
    #[error("the language model's answer could not be read: {detail}")]
    Malformed { detail: String },
}

fn silent_when(midway: &bool) -> &'static str {
    if *midway {
        "in the middle of its answer"
    } else {
        "before answering"
    }
}

impl LlmError {
    fn retryable(&self) -> bool {
        matches!(
            self,
            LlmError::Connect { .. } | LlmError::Busy { .. }
                | LlmError::Interrupted { .. }
        )
    }
}

/// One message of the chat, as the API takes it.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct ApiMessage {
    pub role: &'static str,
    pub content: String,
    /// An assistant turn's calls of the read-only tools (as the server sent them).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tool_calls: Option<Value>,
    /// A tool's result: the call it answers.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tool_call_id: Option<String>,
}

impl ApiMessage {
    pub fn new(role: &'static str, content: impl Into<String>) -> Self {
        ApiMessage { role, content: content.into(), ..Default::default() }
    }

    /// The model's turn that asked these read-only tools.
    pub fn asked(text: &str, queries: &[ToolQuery]) -> Self {
        let calls: Vec<Value> = queries
            .iter()
            .map(|q| json!({"id": q.id, "type": "function", "function": {"name": q.name, "arguments": q.arguments}}))
            .collect();
        ApiMessage { role: "assistant", content: text.to_owned(), tool_calls: Some(Value::Array(calls)), tool_call_id: None }
    }

    /// A read-only tool's result, for the call `id`.
    pub fn tool_result(id: &str, result: &Value) -> Self {
        ApiMessage { role: "tool", content: result.to_string(), tool_calls: None, tool_call_id: Some(id.to_owned()) }
    }
}

/// A model's call of one of the caller's read-only tools ([`TurnOptions::tools`]).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ToolQuery {
    pub id: String,
    pub name: String,
    /// As the model wrote them (JSON, maybe not valid).
    pub arguments: String,
}

/// What one turn may ask of the model besides the proposal tools.
#[derive(Clone, Debug, Default)]
pub struct TurnOptions {
    /// More tools the model may call (read-only ones, run by the caller,
    /// whose calls come back as [`LlmReply::queries`]).
    pub tools: Option<Value>,
    /// For the text fallback, where the server can do constrained output:
    /// the JSON schema the whole answer must follow (`intent`, `target`,
    /// `destination`, `steps`, and `words`: what the worker is told), asked
    /// as `response_format`.
    pub schema: Option<Value>,
    /// The turn's deadline where it spans several requests (rounds of
    /// tools); `None`: `timeout_s` from now.
    pub until: Option<Instant>,
}

/// The blocking client.
pub struct LlmClient {
    http: reqwest::blocking::Client,
    settings: LlmSettings,
    key: Option<Secret>,
    /// Whether the server can take tools: from its capabilities (probed once)
    /// and from a refusal (then never asked again).
    tools_ok: std::sync::OnceLock<bool>,
    tools_refused: std::sync::atomic::AtomicBool,
    /// The server refused `response_format` once: not asked again.
    schema_refused: std::sync::atomic::AtomicBool,
}

impl std::fmt::Debug for LlmClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LlmClient")
            .field("settings", &self.settings)
            .field("key", &self.key)
            .finish()
    }
}

const PROPOSE_TOOL: &str = "propose_task";
const SEQUENCE_TOOL: &str = "propose_sequence";

fn tool_schema() -> Value {
    json!([{
        "type": "function",
        "function": {
            "name": PROPOSE_TOOL,
            "description": "Say which task you understood from the worker's message, or that the worker confirmed or denied your restatement.",
            "parameters": {
                "type": "object",
                "properties": {
                    "intent": {"type": "string", "enum": ["instruct", "confirm", "deny", "clarify", "other"]},
                    "target": {"type": ["string", "null"], "description": "the ID of the element to pick up (the target)"},
                    "destination": {"type": ["string", "null"], "description": "the ID of the element it goes on or into (the destination)"}
                },
                "required": ["intent", "target", "destination"]
            }
        }
    }, {
        "type": "function",
        "function": {
            "name": SEQUENCE_TOOL,
            "description": "Say which tasks you understood, in the order the robot should do them, when the worker asks for several at once (\"all of them\", \"this one there, then that one here\").",
            "parameters": {
                "type": "object",
                "properties": {
                    "intent": {"type": "string", "enum": ["instruct"]},
                    "steps": {
                        "type": "array",
                        "items": {
                            "type": "object",
                            "properties": {
                                "target": {"type": "string", "description": "the ID of the element to pick up"},
                                "destination": {"type": "string", "description": "the ID of where it goes"}
                            },
                            "required": ["target", "destination"]
                        }
                    }
                },
                "required": ["intent", "steps"]
            }
        }
    }])
}

const SCHEMA_INSTRUCTION: &str = "\n\n# Answer format\n\nAnswer with one JSON object: `intent` (instruct, confirm, deny, clarify or other), `target` and `destination` (the IDs you understood, or null), `steps` (for several tasks at once, each a target and a destination; else empty), and `words` (what you say to the worker, one or two sentences).";

/// An answer in the turn's schema: its `words` to show, and the proposal the
/// rest of it says. Not JSON (a server that ignored the schema): the
/// `PROPOSAL` line's reading.
pub fn schema_answer(text: &str) -> (String, Option<ProposeCall>) {
    let t = text.trim();
    // Cut at max_tokens in its words (they come last): what came before
    // them is whole.
    let cut = || {
        let at = t.find("\"words\"")?;
        let head = t[..at].trim_end().trim_end_matches(',');
        serde_json::from_str::<Value>(&format!("{head}}}")).ok()
    };
    let Some(v) = serde_json::from_str::<Value>(t).ok().or_else(cut) else { return split_fallback_proposal(text) };
    let reply = v.get("words").and_then(Value::as_str).unwrap_or_default().trim().to_owned();
    match serde_json::from_value::<ProposeCall>(v) {
        Ok(call) if !call.intent.is_empty() => (reply, Some(call)),
        _ => (reply, None),
    }
}

const FALLBACK_INSTRUCTION: &str = "\n\n# Answer format\n\nEnd every answer with one line `PROPOSAL {\"intent\": \"instruct|confirm|deny|clarify|other\", \"target\": \"<target ID or null>\", \"destination\": \"<destination ID or null>\"}`; for several tasks at once, `PROPOSAL {\"intent\": \"instruct\", \"steps\": [{\"target\": \"<ID>\", \"destination\": \"<ID>\"}, …]}`.";

impl LlmClient {
    /// A client; the key from `api_key` if given, else from the settings'
    /// environment variable (looked up through `env`). A missing key is allowed
    /// for local servers that need none.
    pub fn new(
        settings: LlmSettings,
        api_key: Option<Secret>,
        env: impl Fn(&str) -> Option<String>,
    ) -> Result<Self, LlmError> {
        // rustls needs a crypto provider; ring is ours (aws-lc, rustls' default,
        // is a long C build). ring lacks the post-quantum key exchanges, hence the
        // deprecation; classic TLS 1.2/1.3 is what the servers we talk to offer.
        // Installing twice is fine.
        #[allow(deprecated)]
        let _ = rustls::crypto::ring::default_provider().install_default();
        let key = api_key.or_else(|| {
            env(&settings.api_key_env)
                .filter(|k| !k.trim().is_empty())
                .map(Secret::new)
        });
        // Each request sets its own wait (the deadline's rest, or the stall limit).
        let http = reqwest::blocking::Client::builder()
            .timeout(Duration::from_secs_f32(settings.timeout_s.max(0.1)))
            .connect_timeout(Duration::from_secs_f32(settings.connect_timeout_s.max(0.1)))
            .user_agent(concat!("cobuild/", env!("CARGO_PKG_VERSION")))
            .build()
            .map_err(|e| LlmError::Connect {
                url: settings.base_url.clone(),
                detail: e.to_string(),
            })?;
        Ok(LlmClient {
            http,
            settings,
            key,
            tools_ok: std::sync::OnceLock::new(),
            tools_refused: std::sync::atomic::AtomicBool::new(false),
            schema_refused: std::sync::atomic::AtomicBool::new(false),
        })
    }

    /// Whether this turn asks for the tool: the settings allow it, no refusal
    /// has been seen, and the server's capabilities (where it reports them) say
    /// its chat template can do tools.
    pub fn uses_tools(&self) -> bool {
        self.settings.tools
            && !self.tools_refused.load(std::sync::atomic::Ordering::Relaxed)
            && *self.tools_ok.get_or_init(|| self.probe_tools())
    }

    /// `GET /props` at the server's root (llama.cpp's server): its chat
    /// template's capabilities. Servers without it (OpenAI, Ollama, vLLM) are
    /// taken at their word: tools until refused.
    fn probe_tools(&self) -> bool {
        let base = self.settings.base_url.trim_end_matches('/');
        let root = base.strip_suffix("/v1").unwrap_or(base);
        let url = format!("{root}/props");
        let wait = Duration::from_secs_f32(self.settings.stall_timeout_s.clamp(0.1, 5.0));
        let mut req = self.http.get(&url).timeout(wait);
        if let Some(k) = &self.key {
            req = req.bearer_auth(k.expose());
        }
        let Ok(resp) = req.send() else { return true };
        if resp.status().as_u16() != 200 {
            return true;
        }
        let Ok(props) = resp.json::<Value>() else { return true };
        let caps = props.get("chat_template_caps").unwrap_or(&props);
        match caps.get("supports_tools").and_then(Value::as_bool) {
            Some(false) => {
                tracing::info!(
                    "LLM: {url} says the model's chat template can't do tools; asking for a PROPOSAL line instead"
                );
                false
            }
            _ => true,
        }
    }

    pub fn settings(&self) -> &LlmSettings {
        &self.settings
    }

    pub fn has_key(&self) -> bool {
        self.key.is_some()
    }

    fn url(&self) -> String {
        format!(
            "{}/chat/completions",
            self.settings.base_url.trim_end_matches('/')
        )
    }

    /// One turn: the system prompt, the conversation so far, the new message.
    /// `on_delta` sees the text as it streams. Retries what is worth retrying.
    pub fn complete(
        &self,
        messages: &[ApiMessage],
        on_delta: &mut dyn FnMut(&str),
    ) -> Result<LlmReply, LlmError> {
        self.complete_turn(messages, &TurnOptions::default(), on_delta)
    }

    /// [`LlmClient::complete`], with the caller's read-only tools and, for
    /// the text fallback, an answer schema ([`TurnOptions`]).
    pub fn complete_turn(
        &self,
        messages: &[ApiMessage],
        options: &TurnOptions,
        on_delta: &mut dyn FnMut(&str),
    ) -> Result<LlmReply, LlmError> {
        let deadline =
            options.until.unwrap_or_else(|| Instant::now() + Duration::from_secs_f32(self.settings.timeout_s.max(0.1)));
        let mut tools = self.uses_tools();
        let mut tries = 0;
        loop {
            tries += 1;
            let schema = if tools || self.schema_refused.load(std::sync::atomic::Ordering::Relaxed) || !self.settings.structured {
                None
            } else {
                options.schema.as_ref()
            };
            let extra = if tools { options.tools.as_ref() } else { None };
            match self.try_once(messages, tools, extra, schema, deadline, on_delta) {
                Ok(reply) => return Ok(reply),
                Err(Attempt::SchemaRefused(status, message)) => {
                    tracing::warn!(
                        "LLM: the server refused a response_format ({status}: {message}); asking for a PROPOSAL line from now on"
                    );
                    self.schema_refused.store(true, std::sync::atomic::Ordering::Relaxed);
                    tries -= 1;
                    continue;
                }
                Err(Attempt::ToolsRefused(status, message)) if tools => {
                    tracing::warn!(
                        "LLM: the server refused tools ({status}: {message}); asking for a PROPOSAL line from now on"
                    );
                    self.tools_refused.store(true, std::sync::atomic::Ordering::Relaxed);
                    tools = false;
                    tries -= 1;
                    continue;
                }
                Err(Attempt::ToolsRefused(status, message)) => {
                    return Err(LlmError::Rejected { status, message });
                }
                Err(Attempt::Failed(e, retry_after)) => {
                    let left = deadline.saturating_duration_since(Instant::now());
                    let backoff = self.settings.backoff_s * 2f32.powi(tries as i32 - 1);
                    let wait = retry_after
                        .map(|s| s.min(self.settings.max_retry_after_s))
                        .unwrap_or(backoff);
                    // Not worth it, tried enough, or no time left to wait and
                    // try again: say what happened.
                    if !e.retryable()
                        || tries > self.settings.max_retries
                        || Duration::from_secs_f32(wait.max(0.0)) >= left
                    {
                        return Err(match e {
                            LlmError::Busy {
                                status, message, ..
                            } => LlmError::Busy {
                                status,
                                tries,
                                message,
                            },
                            e => e,
                        });
                    }
                    tracing::warn!(
                        "LLM: {e}; retrying in {wait:.1} s (try {} of {})",
                        tries + 1,
                        self.settings.max_retries + 1
                    );
                    std::thread::sleep(Duration::from_secs_f32(wait.max(0.0)));
                }
            }
        }
    }

    fn try_once(
        &self,
        messages: &[ApiMessage],
        tools: bool,
        extra_tools: Option<&Value>,
        schema: Option<&Value>,
        deadline: Instant,
        on_delta: &mut dyn FnMut(&str),
    ) -> Result<LlmReply, Attempt> {
        let mut msgs = alternate(messages);
        if !tools && let Some(first) = msgs.first_mut().filter(|m| m.role == "system") {
            first.content.push_str(if schema.is_some() { SCHEMA_INSTRUCTION } else { FALLBACK_INSTRUCTION });
        }
        let mut body = json!({
            "model": self.settings.model,
            "messages": msgs,
            "temperature": self.settings.temperature,
            "stream": self.settings.stream,
            "max_tokens": self.settings.max_tokens,
        });
        if tools {
            let mut all = tool_schema();
            if let (Some(all), Some(Value::Array(more))) = (all.as_array_mut(), extra_tools) {
                all.extend(more.iter().cloned());
            }
            body["tools"] = all;
            body["tool_choice"] = json!("auto");
        }
        if let Some(schema) = schema {
            // OpenAI's structured outputs; llama.cpp's server and Ollama's
            // OpenAI endpoint take the same.
            body["response_format"] = json!({
                "type": "json_schema",
                "json_schema": {"name": "cobuild_turn", "strict": true, "schema": schema},
            });
        }
        let url = self.url();
        tracing::debug!(url = %url, model = %self.settings.model, tools, stream = self.settings.stream, key = ?self.key, "LLM request");
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(Attempt::Failed(self.timeout(), None));
        }
        // The request runs on a thread of its own that hands over what comes
        // (headers, lines, the body) through a channel, so that both limits are
        // kept here: the whole turn's, and silence — before the first byte of a
        // streamed answer and between its pieces. (reqwest's blocking time-out
        // is one per wait, and a request's time-out counts the whole body.)
        let stall = Duration::from_secs_f32(self.settings.stall_timeout_s.max(0.05));
        // The request's own time-out, a little past the deadline, only ends
        // the thread; the deadline itself is kept here, with its own message.
        let mut req = self.http.post(&url).json(&body).timeout(left + Duration::from_secs(1));
        if let Some(k) = &self.key {
            req = req.bearer_auth(k.expose());
        }
        let wire = Wire::open(
            req,
            Limits {
                deadline,
                stall,
            },
        );
        let (status, retry_after, is_sse) = match wire.next(!self.settings.stream) {
            Ok(Piece::Head {
                status,
                retry_after,
                sse,
            }) => (status, retry_after, sse),
            Ok(Piece::SendFailed(e)) => return Err(Attempt::Failed(self.transport_error(&e), None)),
            Ok(_) => {
                return Err(Attempt::Failed(
                    LlmError::Interrupted {
                        detail: "the connection closed before an answer".into(),
                    },
                    None,
                ));
            }
            Err(w) => return Err(Attempt::Failed(self.waited(w, false), None)),
        };
        if status != 200 {
            let text = match wire.next(true) {
                Ok(Piece::Body(Ok(t))) => t,
                _ => String::new(),
            };
            let (message, code) = error_message(&text);
            let lower = format!("{message} {code}").to_lowercase();
            // 400 (OpenAI, Ollama, vLLM) or 500 (llama-server without --jinja:
            // "tools param requires --jinja flag") naming what it can't do.
            if tools
                && status != 429
                && (400..600).contains(&status)
                && (lower.contains("tool") || lower.contains("function") || lower.contains("jinja"))
            {
                return Err(Attempt::ToolsRefused(status, message));
            }
            // A 400 (or llama-server's 500) naming the response format;
            // not a busy server's 5xx.
            if schema.is_some()
                && matches!(status, 400 | 422 | 500)
                && (lower.contains("response_format") || lower.contains("json_schema"))
            {
                return Err(Attempt::SchemaRefused(status, message));
            }
            let e = match status {
                401 | 403 => LlmError::Auth { status, message },
                429 if lower.contains("quota") || lower.contains("billing") => {
                    LlmError::Quota { message }
                }
                429 | 500 | 502 | 503 | 504 | 529 => LlmError::Busy {
                    status,
                    tries: 1,
                    message,
                },
                _ => LlmError::Rejected { status, message },
            };
            return Err(Attempt::Failed(e, retry_after));
        }
        // An answer in a schema is JSON: the worker sees its `reply` once it
        // is whole, not the JSON as it streams.
        let mut quiet = |_: &str| {};
        let deltas: &mut dyn FnMut(&str) = if schema.is_some() { &mut quiet } else { on_delta };
        let mut reply = if is_sse {
            read_stream(&wire, deltas).map_err(|e| {
                Attempt::Failed(
                    match e {
                        StreamError::Llm(e) => e,
                        StreamError::Waited(w, midway) => self.waited(w, midway),
                    },
                    None,
                )
            })?
        } else {
            let text = match wire.next(true) {
                Ok(Piece::Body(Ok(t))) => t,
                Ok(Piece::Body(Err(e))) => return Err(Attempt::Failed(self.transport_error(&e), None)),
                Ok(_) => String::new(),
                Err(w) => return Err(Attempt::Failed(self.waited(w, true), None)),
            };
            let r = parse_completion(&text).map_err(|e| Attempt::Failed(e, None))?;
            if !r.text.is_empty() {
                deltas(&r.text);
            }
            r
        };
        if reply.call.is_none() && reply.queries.is_empty() {
            let (text, call) = match schema {
                Some(_) => schema_answer(&reply.text),
                None => split_fallback_proposal(&reply.text),
            };
            reply.text = text;
            reply.call = call;
            if schema.is_some() && !reply.text.is_empty() {
                on_delta(&reply.text);
            }
        }
        if reply.truncated && reply.call.is_none() {
            return Err(Attempt::Failed(
                LlmError::TooLong {
                    max_tokens: self.settings.max_tokens,
                },
                None,
            ));
        }
        Ok(reply)
    }

    fn timeout(&self) -> LlmError {
        LlmError::Timeout {
            url: self.url(),
            seconds: self.settings.timeout_s,
        }
    }

    fn stalled(&self, midway: bool) -> LlmError {
        LlmError::Stalled {
            url: self.url(),
            seconds: self.settings.stall_timeout_s,
            midway,
        }
    }

    /// A wait that ran out: at the deadline, or for silence.
    fn waited(&self, w: Waited, midway: bool) -> LlmError {
        match w {
            Waited::Deadline => self.timeout(),
            Waited::Silent => self.stalled(midway),
        }
    }

    fn transport_error(&self, e: &reqwest::Error) -> LlmError {
        if e.is_timeout() {
            // The request's own time-out is the rest of the turn.
            self.timeout()
        } else if e.is_body() || e.is_decode() {
            LlmError::Interrupted {
                detail: plain_error(e),
            }
        } else {
            LlmError::Connect {
                url: self.url(),
                detail: plain_error(e),
            }
        }
    }
}

/// The time limits of one request.
struct Limits {
    /// The whole turn's.
    deadline: Instant,
    /// The longest silence.
    stall: Duration,
}

/// Why a wait ended without anything.
#[derive(Clone, Copy, Debug)]
enum Waited {
    Deadline,
    Silent,
}

/// What the request's thread hands over, in order.
enum Piece {
    Head {
        status: u16,
        retry_after: Option<f32>,
        sse: bool,
    },
    /// One line of an event stream.
    Line(std::io::Result<String>),
    /// A whole body (not an event stream).
    Body(Result<String, reqwest::Error>),
    SendFailed(reqwest::Error),
    /// The stream ended.
    End,
}

/// One request on its own thread, read through a channel with time limits.
struct Wire {
    rx: std::sync::mpsc::Receiver<Piece>,
    limits: Limits,
}

impl Wire {
    fn open(req: reqwest::blocking::RequestBuilder, limits: Limits) -> Wire {
        let (tx, rx) = std::sync::mpsc::channel();
        // The thread ends with its request: at the end of the answer, at the
        // request's own time-out (the turn's deadline), or when a send finds
        // this side gone.
        std::thread::Builder::new()
            .name("cobuild-llm-http".into())
            .spawn(move || {
                let resp = match req.send() {
                    Ok(r) => r,
                    Err(e) => {
                        tx.send(Piece::SendFailed(e)).ok();
                        return;
                    }
                };
                let status = resp.status().as_u16();
                let retry_after = resp
                    .headers()
                    .get(reqwest::header::RETRY_AFTER)
                    .and_then(|v| v.to_str().ok())
                    .and_then(|v| v.trim().parse::<f32>().ok());
                let sse = resp
                    .headers()
                    .get(reqwest::header::CONTENT_TYPE)
                    .and_then(|v| v.to_str().ok())
                    .is_some_and(|v| v.contains("text/event-stream"));
                if tx.send(Piece::Head { status, retry_after, sse }).is_err() {
                    return;
                }
                if status != 200 || !sse {
                    tx.send(Piece::Body(resp.text())).ok();
                    return;
                }
                for line in BufReader::new(resp).lines() {
                    let failed = line.is_err();
                    if tx.send(Piece::Line(line)).is_err() || failed {
                        return;
                    }
                }
                tx.send(Piece::End).ok();
            })
            .expect("spawn the LLM request thread");
        Wire { rx, limits }
    }

    /// The next piece: waiting until the deadline if `patient` (a whole
    /// answer is made before it is sent), else no longer than the stall limit.
    fn next(&self, patient: bool) -> Result<Piece, Waited> {
        let left = self.limits.deadline.saturating_duration_since(Instant::now());
        let wait = if patient { left } else { left.min(self.limits.stall) };
        match self.rx.recv_timeout(wait) {
            Ok(p) => Ok(p),
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => Ok(Piece::End),
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                Err(if Instant::now() + Duration::from_millis(5) >= self.limits.deadline {
                    Waited::Deadline
                } else {
                    Waited::Silent
                })
            }
        }
    }
}

/// Messages as chat templates take them: the system prompt first, then user
/// and assistant turns alternating. Consecutive turns of one role (the robot's
/// `OKAY!!!`, then "Approved…", then "Done…") are joined into one.
pub fn alternate(messages: &[ApiMessage]) -> Vec<ApiMessage> {
    let mut out: Vec<ApiMessage> = Vec::with_capacity(messages.len());
    for m in messages {
        match out.last_mut() {
            Some(last)
                if last.role == m.role
                    && m.role != "system"
                    && m.role != "tool"
                    && last.tool_calls.is_none()
                    && m.tool_calls.is_none() =>
            {
                last.content.push_str("\n\n");
                last.content.push_str(&m.content);
            }
            _ => out.push(m.clone()),
        }
    }
    out
}

enum Attempt {
    /// The server can't take tools: its status and words.
    ToolsRefused(u16, String),
    /// The server can't take a `response_format`: its status and words.
    SchemaRefused(u16, String),
    /// The error, and the `Retry-After` seconds if the server sent one.
    Failed(LlmError, Option<f32>),
}

/// The innermost cause of a transport error, which says the most.
fn plain_error(e: &reqwest::Error) -> String {
    let mut msg = e.to_string();
    let mut src: Option<&dyn std::error::Error> = std::error::Error::source(e);
    while let Some(s) = src {
        msg = s.to_string();
        src = s.source();
    }
    msg
}

/// The message and code of an error body, whatever its shape.
pub fn error_message(body: &str) -> (String, String) {
    let trimmed = body.trim();
    if let Ok(v) = serde_json::from_str::<Value>(trimmed) {
        let err = v.get("error").unwrap_or(&v);
        let code = err
            .get("code")
            .or_else(|| err.get("type"))
            .map(|c| {
                c.as_str()
                    .map(str::to_owned)
                    .unwrap_or_else(|| c.to_string())
            })
            .unwrap_or_default();
        if let Some(s) = err.as_str() {
            return (s.to_owned(), code);
        }
        if let Some(m) = err.get("message").and_then(Value::as_str) {
            return (m.to_owned(), code);
        }
        if let Some(m) = v.get("message").and_then(Value::as_str) {
            return (m.to_owned(), code);
        }
        return (truncate(trimmed), code);
    }
    if trimmed.is_empty() {
        ("(no details)".into(), String::new())
    } else {
        (truncate(trimmed), String::new())
    }
}

fn truncate(s: &str) -> String {
    let mut out: String = s.chars().take(300).collect();
    if s.chars().count() > 300 {
        out.push('…');
    }
    out
}

/// A non-streamed completion.
pub fn parse_completion(body: &str) -> Result<LlmReply, LlmError> {
    let v: Value = serde_json::from_str(body).map_err(|e| LlmError::Malformed {
        detail: format!("{e} in {}", truncate(body)),
    })?;
    let msg = v
        .pointer("/choices/0/message")
        .ok_or_else(|| LlmError::Malformed {
            detail: format!("no choices[0].message in {}", truncate(body)),
        })?;
    let text = msg
        .get("content")
        .and_then(Value::as_str)
        .unwrap_or_default()
        .to_owned();
    let truncated = v.pointer("/choices/0/finish_reason").and_then(Value::as_str) == Some("length");
    let mut call = None;
    let mut queries = Vec::new();
    if let Some(calls) = msg.get("tool_calls").and_then(Value::as_array) {
        for c in calls {
            let name = c.pointer("/function/name").and_then(Value::as_str);
            if let Some(n) = name.filter(|n| *n != PROPOSE_TOOL && *n != SEQUENCE_TOOL) {
                queries.push(ToolQuery {
                    id: c.get("id").and_then(Value::as_str).map_or_else(|| format!("call_{}", queries.len()), str::to_owned),
                    name: n.to_owned(),
                    arguments: c.pointer("/function/arguments").and_then(Value::as_str).unwrap_or("{}").to_owned(),
                });
            }
            if name == Some(PROPOSE_TOOL) || name == Some(SEQUENCE_TOOL) {
                let args = c
                    .pointer("/function/arguments")
                    .and_then(Value::as_str)
                    .unwrap_or("{}");
                match parse_call(args) {
                    Ok(c) => call = Some(c),
                    // Arguments cut off at max_tokens: said as a too-long answer.
                    Err(_) if truncated => {}
                    Err(e) => return Err(e),
                }
            }
        }
    }
    Ok(LlmReply {
        text,
        call,
        queries,
        truncated,
    })
}

fn parse_call(args: &str) -> Result<ProposeCall, LlmError> {
    serde_json::from_str(args).map_err(|e| LlmError::Malformed {
        detail: format!("propose_task arguments {}: {e}", truncate(args)),
    })
}

/// Why a stream ended early.
enum StreamError {
    Llm(LlmError),
    /// A wait ran out; whether part of the answer had come.
    Waited(Waited, bool),
}

impl From<LlmError> for StreamError {
    fn from(e: LlmError) -> Self {
        StreamError::Llm(e)
    }
}

/// Reads an SSE stream of chunks: text deltas to `on_delta`, tool-call argument
/// pieces joined by index. A stream that ends without `[DONE]` (and without a
/// finish reason) broke off; one still going at the deadline is cut there.
fn read_stream(wire: &Wire, on_delta: &mut dyn FnMut(&str)) -> Result<LlmReply, StreamError> {
    let mut acc = StreamAcc::default();
    let mut data = String::new();
    let mut midway = false;
    loop {
        let line = match wire.next(false) {
            Ok(Piece::Line(Ok(l))) => l,
            Ok(Piece::Line(Err(_))) if Instant::now() >= wire.limits.deadline => {
                return Err(StreamError::Waited(Waited::Deadline, midway));
            }
            Ok(Piece::Line(Err(e))) => {
                return Err(StreamError::Llm(LlmError::Interrupted {
                    detail: e.to_string(),
                }));
            }
            Ok(_) => break,
            Err(w) => return Err(StreamError::Waited(w, midway)),
        };
        let line = line.trim_end_matches('\r');
        if let Some(d) = line.strip_prefix("data:") {
            if !data.is_empty() {
                data.push('\n');
            }
            data.push_str(d.strip_prefix(' ').unwrap_or(d));
        } else if line.is_empty() && !data.is_empty() {
            // A blank line ends one event.
            midway = true;
            if acc.event(&std::mem::take(&mut data), on_delta)? {
                break;
            }
        }
        // Other lines: comments (":"), `event:`/`id:` fields, keep-alives.
    }
    if !data.is_empty() {
        acc.event(&data, on_delta)?;
    }
    if !acc.finished {
        return Err(StreamError::Llm(LlmError::Interrupted {
            detail: "the stream ended without [DONE]".into(),
        }));
    }
    let truncated = acc.finish_reason.as_deref() == Some("length");
    let mut call = None;
    let mut queries = Vec::new();
    for (i, (name, args)) in acc.calls.into_iter().enumerate() {
        if !name.is_empty() && name != PROPOSE_TOOL && name != SEQUENCE_TOOL {
            let id = acc.ids.get(i).filter(|id| !id.is_empty()).cloned().unwrap_or_else(|| format!("call_{i}"));
            queries.push(ToolQuery { id, name: name.clone(), arguments: args.clone() });
        }
        if name == PROPOSE_TOOL || name == SEQUENCE_TOOL {
            match parse_call(if args.trim().is_empty() { "{}" } else { &args }) {
                Ok(c) => call = Some(c),
                Err(_) if truncated => {}
                Err(e) => return Err(e.into()),
            }
        }
    }
    Ok(LlmReply {
        text: acc.text,
        call,
        queries,
        truncated,
    })
}

#[derive(Default)]
struct StreamAcc {
    text: String,
    /// (name, arguments) by tool-call index.
    calls: Vec<(String, String)>,
    /// Each call's ID, by index.
    ids: Vec<String>,
    finished: bool,
    finish_reason: Option<String>,
}

impl StreamAcc {
    /// One event's data; true at `[DONE]`.
    fn event(&mut self, event: &str, on_delta: &mut dyn FnMut(&str)) -> Result<bool, LlmError> {
        if event.trim() == "[DONE]" {
            self.finished = true;
            return Ok(true);
        }
        let v: Value = serde_json::from_str(event).map_err(|e| LlmError::Malformed {
            detail: format!("{e} in stream event {}", truncate(event)),
        })?;
        if let Some(err) = v.get("error") {
            let (message, _) = error_message(&json!({ "error": err }).to_string());
            return Err(LlmError::Interrupted { detail: message });
        }
        let Some(choice) = v.pointer("/choices/0") else {
            return Ok(false);
        };
        if let Some(t) = choice.pointer("/delta/content").and_then(Value::as_str)
            && !t.is_empty()
        {
            self.text.push_str(t);
            on_delta(t);
        }
        if let Some(tc) = choice
            .pointer("/delta/tool_calls")
            .and_then(Value::as_array)
        {
            for c in tc {
                let i = c.get("index").and_then(Value::as_u64).unwrap_or(0) as usize;
                if self.calls.len() <= i {
                    self.calls.resize(i + 1, (String::new(), String::new()));
                    self.ids.resize(i + 1, String::new());
                }
                if let Some(id) = c.get("id").and_then(Value::as_str) {
                    self.ids[i] = id.to_owned();
                }
                if let Some(n) = c.pointer("/function/name").and_then(Value::as_str) {
                    self.calls[i].0.push_str(n);
                }
                if let Some(a) = c.pointer("/function/arguments").and_then(Value::as_str) {
                    self.calls[i].1.push_str(a);
                }
            }
        }
        if let Some(f) = choice.get("finish_reason").filter(|f| !f.is_null()) {
            self.finished = true;
            self.finish_reason = f.as_str().map(str::to_owned);
        }
        Ok(false)
    }
}

/// For servers without tools: a trailing `PROPOSAL {…}` line (or a fenced JSON
/// block) is the proposal; the rest is the text to show.
pub fn split_fallback_proposal(text: &str) -> (String, Option<ProposeCall>) {
    if let Some(i) = text.rfind("PROPOSAL") {
        let rest = &text[i + "PROPOSAL".len()..];
        if let (Some(a), Some(b)) = (rest.find('{'), rest.rfind('}'))
            && let Ok(call) = serde_json::from_str::<ProposeCall>(&rest[a..=b])
        {
            return (text[..i].trim_end().to_owned(), Some(call));
        }
    }
    if let Some(i) = text.rfind("```json") {
        let rest = &text[i + 7..];
        if let Some(end) = rest.find("```")
            && let Ok(call) = serde_json::from_str::<ProposeCall>(rest[..end].trim())
        {
            return (text[..i].trim_end().to_owned(), Some(call));
        }
    }
    (text.to_owned(), None)
}
