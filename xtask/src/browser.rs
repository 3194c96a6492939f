//! `cargo xtask report-check`: the evaluation report page in a real browser. It runs a short
//! `subdiff eval` (two rope pairs, the Subgoal Diffuser, 20 steps) into
//! `target/report-check/`, opens its `report.html` in Debian's headless Chromium through the
//! DevTools protocol at two steps set through the URL fragment, and fails if the page logs a
//! console error or throws, if the step shown is not the fragment's, or if the two screenshots
//! of the drawing area are the same. `--screenshot FILE` also saves the whole page at the
//! first step (the README's picture).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail, ensure};
use base64::Engine;
use serde_json::{Value, json};
use tungstenite::{Message, WebSocket, stream::MaybeTlsStream};

/// The steps the page is opened at.
const STEPS: [usize; 2] = [2, 18];

/// Runs the check; `args` may hold `--screenshot FILE`.
pub fn check(root: &Path, args: &[String]) -> Result<ExitStatus> {
    let screenshot = match args {
        [] => None,
        [flag, file] if flag == "--screenshot" => Some(PathBuf::from(file)),
        _ => bail!("usage: cargo xtask report-check [--screenshot FILE]"),
    };
    let chromium = ensure_chromium()?;
    let out = root.join("target").join("report-check");
    let status = crate::cargo(
        root,
        &[
            "run",
            "--quiet",
            "--package",
            "subdiff-cli",
            "--",
            "eval",
            "--task",
            "rope",
            "--method",
            "subgoal-diffuser",
            "--only",
            "s-shape,hook",
            "--steps",
            "20",
            "--threads",
            "1",
            "--out",
        ],
        &[out.display().to_string()],
    )?;
    if !status.success() {
        return Ok(status);
    }
    let page = out.join("report.html");
    let mut browser = Browser::launch(&chromium)?;
    let mut clips = Vec::new();
    for (i, step) in STEPS.into_iter().enumerate() {
        let url = format!("file://{}#episode=1&step={step}", page.display());
        let shot = browser.visit(&url, step)?;
        if i == 0
            && let Some(file) = &screenshot
        {
            std::fs::write(file, &shot.page)
                .with_context(|| format!("writing {}", file.display()))?;
            println!(
                "report-check: the page at step {step} saved to {}",
                file.display()
            );
        }
        clips.push(shot.drawing);
    }
    ensure!(
        clips[0] != clips[1],
        "the drawing area is the same at steps {STEPS:?}: the page does not follow the step"
    );
    println!(
        "report-check: {} opened at steps {STEPS:?} in headless Chromium: no console error, \
         the drawing area differs",
        page.display()
    );
    Ok(ExitStatus::default())
}

/// Debian's Chromium, installed through apt when missing and running as root.
fn ensure_chromium() -> Result<PathBuf> {
    let path = PathBuf::from("/usr/bin/chromium");
    if !path.is_file() {
        crate::apt::install("chromium")?;
    }
    ensure!(
        path.is_file(),
        "{} is missing after installing chromium",
        path.display()
    );
    Ok(path)
}

/// Two screenshots of the page at one step: the drawing area and the whole page, PNG.
struct Shot {
    drawing: Vec<u8>,
    page: Vec<u8>,
}

/// A headless Chromium and a DevTools connection to its page.
struct Browser {
    child: Child,
    socket: WebSocket<MaybeTlsStream<TcpStream>>,
    next_id: u64,
    /// The events received since the last navigation.
    events: Vec<String>,
    _profile: TempDir,
}

impl Browser {
    fn launch(chromium: &Path) -> Result<Self> {
        let profile = TempDir::new()?;
        let mut child = Command::new(chromium)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--window-size=1150,1150",
                "--remote-debugging-port=0",
            ])
            .arg(format!("--user-data-dir={}", profile.0.display()))
            .arg("about:blank")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .with_context(|| format!("cannot start {}", chromium.display()))?;
        let stderr = child.stderr.take().context("chromium's stderr")?;
        let mut lines = BufReader::new(stderr).lines();
        let port = loop {
            let line = lines
                .next()
                .context("chromium exited before opening DevTools")??;
            if let Some(rest) = line.split("DevTools listening on ws://127.0.0.1:").nth(1) {
                break rest.split('/').next().unwrap_or_default().to_string();
            }
        };
        // Keep reading chromium's stderr, so that it never blocks on a full pipe.
        std::thread::spawn(move || for _ in lines {});
        let targets: Value = serde_json::from_str(&http_get(&port, "/json/list")?)?;
        let url = targets
            .as_array()
            .and_then(|t| t.iter().find(|t| t["type"] == "page"))
            .and_then(|t| t["webSocketDebuggerUrl"].as_str())
            .context("chromium lists no page target")?
            .to_string();
        let (socket, _) = tungstenite::connect(url.as_str()).context("connecting to DevTools")?;
        if let MaybeTlsStream::Plain(stream) = socket.get_ref() {
            // A page that never answers fails the check instead of hanging it.
            stream.set_read_timeout(Some(Duration::from_secs(60)))?;
        }
        let mut browser = Self {
            child,
            socket,
            next_id: 0,
            events: Vec::new(),
            _profile: profile,
        };
        for method in ["Runtime.enable", "Log.enable", "Page.enable"] {
            browser.call(method, json!({}), &mut Vec::new())?;
        }
        Ok(browser)
    }

    /// Opens `url`, waits for its load, checks that it shows `step` and logged no error, and
    /// takes the screenshots.
    fn visit(&mut self, url: &str, step: usize) -> Result<Shot> {
        let mut errors = Vec::new();
        self.call(
            "Page.navigate",
            json!({ "url": "about:blank" }),
            &mut errors,
        )?;
        self.wait_for("Page.loadEventFired", &mut errors)?;
        self.call("Page.navigate", json!({ "url": url }), &mut errors)?;
        self.wait_for("Page.loadEventFired", &mut errors)?;
        let shown = self.evaluate("document.getElementById('step').textContent", &mut errors)?;
        let rect = self.evaluate(
            "JSON.stringify(document.getElementById('top').getBoundingClientRect())",
            &mut errors,
        )?;
        ensure!(
            errors.is_empty(),
            "{url}: the page reported errors: {errors:#?}"
        );
        let shown = shown.as_str().unwrap_or_default().to_string();
        ensure!(
            shown.starts_with(&format!("step {step} of")),
            "{url}: the page shows `{shown}`, not step {step}"
        );
        let rect: Value = serde_json::from_str(rect.as_str().unwrap_or("{}"))?;
        let clip = json!({
            "x": rect["x"], "y": rect["y"], "width": rect["width"], "height": rect["height"],
            "scale": 1,
        });
        let drawing = self.screenshot(json!({ "format": "png", "clip": clip }), &mut errors)?;
        let page = self.screenshot(json!({ "format": "png" }), &mut errors)?;
        ensure!(
            errors.is_empty(),
            "{url}: the page reported errors: {errors:#?}"
        );
        Ok(Shot { drawing, page })
    }

    fn screenshot(&mut self, params: Value, errors: &mut Vec<String>) -> Result<Vec<u8>> {
        let result = self.call("Page.captureScreenshot", params, errors)?;
        let data = result["data"]
            .as_str()
            .context("a screenshot without data")?;
        Ok(base64::engine::general_purpose::STANDARD.decode(data)?)
    }

    fn evaluate(&mut self, expression: &str, errors: &mut Vec<String>) -> Result<Value> {
        let params = json!({ "expression": expression, "returnByValue": true });
        let result = self.call("Runtime.evaluate", params, errors)?;
        if let Some(exception) = result.get("exceptionDetails") {
            bail!("evaluating `{expression}` threw: {exception}");
        }
        Ok(result["result"]["value"].clone())
    }

    /// Sends a command and returns its result, collecting the errors the events report.
    fn call(&mut self, method: &str, params: Value, errors: &mut Vec<String>) -> Result<Value> {
        self.next_id += 1;
        let id = self.next_id;
        let message = json!({ "id": id, "method": method, "params": params }).to_string();
        self.socket.send(Message::text(message))?;
        loop {
            let reply = self.receive(errors)?;
            if reply["id"] == id {
                if let Some(error) = reply.get("error") {
                    bail!("DevTools {method}: {error}");
                }
                return Ok(reply["result"].clone());
            }
        }
    }

    /// Waits for `event` (if not already received), then forgets the events received.
    fn wait_for(&mut self, event: &str, errors: &mut Vec<String>) -> Result<()> {
        let deadline = Instant::now() + Duration::from_secs(60);
        while !self.events.iter().any(|e| e == event) {
            ensure!(Instant::now() < deadline, "no {event} within 60 s");
            self.receive(errors)?;
        }
        self.events.clear();
        Ok(())
    }

    /// The next DevTools message; console errors, exceptions and error log entries go to
    /// `errors`.
    fn receive(&mut self, errors: &mut Vec<String>) -> Result<Value> {
        let text = match self.socket.read()? {
            Message::Text(text) => text.to_string(),
            _ => return Ok(Value::Null),
        };
        let message: Value = serde_json::from_str(&text)?;
        if let Some(event) = message["method"].as_str() {
            self.events.push(event.to_string());
        }
        let params = &message["params"];
        match message["method"].as_str() {
            Some("Runtime.exceptionThrown") => errors.push(params["exceptionDetails"].to_string()),
            Some("Runtime.consoleAPICalled")
                if matches!(params["type"].as_str(), Some("error" | "assert")) =>
            {
                errors.push(params["args"].to_string())
            }
            Some("Log.entryAdded") if params["entry"]["level"] == "error" => {
                errors.push(params["entry"].to_string())
            }
            _ => {}
        }
        Ok(message)
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A fresh folder removed on drop (the browser's profile).
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Result<Self> {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)?
            .as_nanos();
        let path =
            std::env::temp_dir().join(format!("subdiff-chromium-{}-{nanos}", std::process::id()));
        std::fs::create_dir_all(&path)?;
        Ok(Self(path))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The body of an HTTP GET on the local DevTools port (retried while the server starts).
fn http_get(port: &str, path: &str) -> Result<String> {
    let mut last = String::new();
    for _ in 0..50 {
        let mut stream = TcpStream::connect(format!("127.0.0.1:{port}"))?;
        stream.set_read_timeout(Some(Duration::from_secs(10)))?;
        write!(
            stream,
            "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n"
        )?;
        // The server keeps the connection open: read the headers, then Content-Length bytes.
        let mut reader = BufReader::new(stream);
        let mut length = 0;
        loop {
            let mut line = String::new();
            if reader.read_line(&mut line)? == 0 || line == "\r\n" {
                break;
            }
            if let Some((name, value)) = line.split_once(':')
                && name.eq_ignore_ascii_case("content-length")
            {
                length = value.trim().parse()?;
            }
            last.push_str(&line);
        }
        if length > 0 {
            let mut body = vec![0; length];
            reader.read_exact(&mut body)?;
            return Ok(String::from_utf8(body)?);
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    bail!("DevTools answered {path} with no body: {last:?}")
}
