//! A scripted OpenAI-compatible server on 127.0.0.1, speaking real HTTP/1.1 (and
//! SSE), one connection per scripted response. It records every request.
//! `GET /props` (llama.cpp's capabilities) is answered apart from the script:
//! with the capabilities given to [`MockServer::with_props`], else 404.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// One scripted answer.
#[derive(Clone)]
pub enum Step {
    /// Status, extra headers, body.
    Reply(u16, Vec<(String, String)>, String),
    /// SSE events (each a JSON data payload or "[DONE]"), sent one by one.
    Stream(Vec<String>),
    /// SSE events, then the connection is dropped mid-stream.
    StreamCut(Vec<String>),
    /// Wait this long before answering with the step inside.
    Slow(Duration, Box<Step>),
    /// SSE events, each sent after its pause (a slow model, a stall midway).
    StreamTimed(Vec<(Duration, String)>),
}

#[derive(Clone, Debug)]
pub struct Recorded {
    pub headers: Vec<(String, String)>,
    pub body: serde_json::Value,
}

pub struct MockServer {
    pub base_url: String,
    pub requests: Arc<Mutex<Vec<Recorded>>>,
    /// How many times `GET /props` was asked.
    pub probes: Arc<Mutex<usize>>,
    handle: Option<JoinHandle<()>>,
}

impl MockServer {
    pub fn start(steps: Vec<Step>) -> MockServer {
        Self::with_props(None, steps)
    }

    /// A server that reports these capabilities at `GET /props`.
    pub fn with_props(props: Option<serde_json::Value>, steps: Vec<Step>) -> MockServer {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let requests = Arc::new(Mutex::new(Vec::new()));
        let probes = Arc::new(Mutex::new(0));
        let (rec, asked) = (requests.clone(), probes.clone());
        let handle = std::thread::spawn(move || {
            let mut steps = steps.into_iter();
            loop {
                let Ok((stream, _)) = listener.accept() else {
                    return;
                };
                stream.set_read_timeout(Some(Duration::from_secs(10))).ok();
                let Some((path, r)) = read_request(&stream) else {
                    continue;
                };
                if path == "/props" {
                    *asked.lock().unwrap() += 1;
                    let step = match &props {
                        Some(p) => Step::Reply(200, vec![], p.to_string()),
                        None => Step::Reply(404, vec![], "Not Found".into()),
                    };
                    answer(&mut { stream }, step);
                    continue;
                }
                rec.lock().unwrap().push(r);
                let Some(step) = steps.next() else {
                    return;
                };
                answer(&mut { stream }, step);
                if steps.len() == 0 {
                    return;
                }
            }
        });
        MockServer {
            base_url: format!("http://{addr}/v1"),
            requests,
            probes,
            handle: Some(handle),
        }
    }

    pub fn count(&self) -> usize {
        self.requests.lock().unwrap().len()
    }
}

impl Drop for MockServer {
    fn drop(&mut self) {
        // The thread ends when its script does; don't wait for one left waiting.
        if let Some(h) = self.handle.take()
            && h.is_finished()
        {
            h.join().ok();
        }
    }
}

/// The request's path and what was recorded of it.
fn read_request(stream: &TcpStream) -> Option<(String, Recorded)> {
    let mut reader = BufReader::new(stream);
    let mut line = String::new();
    reader.read_line(&mut line).ok()?;
    let path = line.split_whitespace().nth(1).unwrap_or_default().to_owned();
    let mut headers = Vec::new();
    let mut len = 0usize;
    loop {
        let mut h = String::new();
        reader.read_line(&mut h).ok()?;
        let h = h.trim_end();
        if h.is_empty() {
            break;
        }
        if let Some((k, v)) = h.split_once(':') {
            if k.eq_ignore_ascii_case("content-length") {
                len = v.trim().parse().unwrap_or(0);
            }
            headers.push((k.trim().to_ascii_lowercase(), v.trim().to_owned()));
        }
    }
    let mut body = vec![0; len];
    reader.read_exact(&mut body).ok()?;
    Some((
        path,
        Recorded {
            headers,
            body: serde_json::from_slice(&body).unwrap_or(serde_json::Value::Null),
        },
    ))
}

fn answer(stream: &mut TcpStream, step: Step) {
    match step {
        Step::Slow(d, inner) => {
            std::thread::sleep(d);
            answer(stream, *inner);
        }
        Step::Reply(status, headers, body) => {
            let mut head = format!(
                "HTTP/1.1 {status} X\r\nContent-Length: {}\r\nConnection: close\r\n",
                body.len()
            );
            if !headers
                .iter()
                .any(|(k, _)| k.eq_ignore_ascii_case("content-type"))
            {
                head.push_str("Content-Type: application/json\r\n");
            }
            for (k, v) in headers {
                head.push_str(&format!("{k}: {v}\r\n"));
            }
            head.push_str("\r\n");
            stream.write_all(head.as_bytes()).ok();
            stream.write_all(body.as_bytes()).ok();
        }
        Step::Stream(events) => stream_events(stream, &paced(&events), false),
        Step::StreamCut(events) => stream_events(stream, &paced(&events), true),
        Step::StreamTimed(events) => stream_events(stream, &events, false),
    }
    stream.flush().ok();
}

fn paced(events: &[String]) -> Vec<(Duration, String)> {
    events
        .iter()
        .map(|e| (Duration::from_millis(5), e.clone()))
        .collect()
}

fn stream_events(stream: &mut TcpStream, events: &[(Duration, String)], cut: bool) {
    // Chunked transfer, as real servers stream.
    let head = "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nTransfer-Encoding: chunked\r\nConnection: close\r\n\r\n";
    stream.write_all(head.as_bytes()).ok();
    stream.flush().ok();
    for (pause, e) in events {
        std::thread::sleep(*pause);
        let chunk = format!("data: {e}\n\n");
        if stream
            .write_all(format!("{:x}\r\n{chunk}\r\n", chunk.len()).as_bytes())
            .is_err()
        {
            return; // the client gave up
        }
        stream.flush().ok();
    }
    if !cut {
        stream.write_all(b"0\r\n\r\n").ok();
    }
    // A cut stream just closes, without the last chunk.
}

/// A streamed text delta event.
pub fn delta(text: &str) -> String {
    serde_json::json!({"choices": [{"index": 0, "delta": {"content": text}, "finish_reason": null}]}).to_string()
}

/// A streamed tool-call piece.
pub fn tool_delta(index: usize, name: Option<&str>, args: &str) -> String {
    let mut f = serde_json::json!({"arguments": args});
    if let Some(n) = name {
        f["name"] = serde_json::json!(n);
    }
    serde_json::json!({"choices": [{"index": 0, "delta": {"tool_calls": [{"index": index, "id": "call_1", "type": "function", "function": f}]}, "finish_reason": null}]}).to_string()
}

pub fn finish(reason: &str) -> String {
    serde_json::json!({"choices": [{"index": 0, "delta": {}, "finish_reason": reason}]}).to_string()
}

/// A whole (non-streamed) completion with a propose_task call.
pub fn completion(text: &str, call: Option<serde_json::Value>) -> String {
    let mut msg = serde_json::json!({"role": "assistant", "content": text});
    if let Some(c) = call {
        msg["tool_calls"] = serde_json::json!([{"id": "call_1", "type": "function", "function": {"name": "propose_task", "arguments": c.to_string()}}]);
    }
    serde_json::json!({"id": "x", "object": "chat.completion", "choices": [{"index": 0, "message": msg, "finish_reason": "stop"}]}).to_string()
}

/// A chat completion whose tool call is `propose_sequence` with these
/// (target, destination) steps.
pub fn sequence_completion(text: &str, steps: &[(&str, &str)]) -> String {
    let args = serde_json::json!({
        "intent": "instruct",
        "steps": steps.iter().map(|(t, d)| serde_json::json!({"target": t, "destination": d})).collect::<Vec<_>>(),
    });
    let msg = serde_json::json!({"role": "assistant", "content": text, "tool_calls": [{"id": "call_1", "type": "function", "function": {"name": "propose_sequence", "arguments": args.to_string()}}]});
    serde_json::json!({"id": "x", "object": "chat.completion", "choices": [{"index": 0, "message": msg, "finish_reason": "stop"}]}).to_string()
}

pub fn json_reply(body: String) -> Step {
    Step::Reply(200, vec![], body)
}

/// The arguments of a `propose_task` call.
pub fn task_call(intent: &str, target: Option<&str>, destination: Option<&str>) -> serde_json::Value {
    serde_json::json!({"intent": intent, "target": target, "destination": destination})
}

/// A model that takes `delay` to ask which panel is meant (a turn that
/// changes nothing, long enough for the robot to report meanwhile).
pub fn slow_clarify(delay: Duration) -> Step {
    Step::Slow(delay, Box::new(json_reply(completion("Which panel do you mean?", Some(task_call("clarify", None, None))))))
}
