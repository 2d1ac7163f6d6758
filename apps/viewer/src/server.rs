//! The page's server: HTTP for the page and its embedded assets (nothing is fetched from
//! elsewhere), a WebSocket at `/ws` for the session. Loopback only.
//!
//! Routes: `/` the page; `/viewer.js`, `/style.css`; `/vendor/three/...` three.js and its
//! licence; `/mesh/<source|target>/<i>` a hand's link mesh (read from disk when asked);
//! `/scene.json` the scene message; `/inputs.csv` every input stepped so far
//! ([`Session::inputs_csv`]); `/ws` the session's WebSocket.

use crate::Session;
use std::io::Read;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use tungstenite::protocol::Role;
use tungstenite::{Message, WebSocket};

/// One embedded file: its route, content type and bytes.
struct Asset {
    route: &'static str,
    content_type: &'static str,
    bytes: &'static [u8],
}

/// An asset served at `/<file>`, embedded from `assets/<file>`.
macro_rules! asset {
    ($file:literal, $ty:expr) => {
        Asset {
            route: concat!("/", $file),
            content_type: $ty,
            bytes: include_bytes!(concat!("../assets/", $file)),
        }
    };
}

const JS: &str = "text/javascript; charset=utf-8";

static ASSETS: &[Asset] = &[
    Asset {
        route: "/",
        content_type: "text/html; charset=utf-8",
        bytes: include_bytes!("../assets/index.html"),
    },
    asset!("viewer.js", JS),
    asset!("style.css", "text/css; charset=utf-8"),
    asset!("vendor/three/three.module.js", JS),
    asset!("vendor/three/three.core.js", JS),
    asset!("vendor/three/OrbitControls.js", JS),
    asset!("vendor/three/STLLoader.js", JS),
    asset!("vendor/three/OBJLoader.js", JS),
    asset!("vendor/three/LICENSE", "text/plain; charset=utf-8"),
];

fn header(name: &str, value: &str) -> tiny_http::Header {
    tiny_http::Header::from_bytes(name.as_bytes(), value.as_bytes()).expect("a valid ASCII header")
}

fn respond(req: tiny_http::Request, status: u16, content_type: &str, body: Vec<u8>) {
    let r = tiny_http::Response::from_data(body)
        .with_status_code(status)
        .with_header(header("Content-Type", content_type))
        .with_header(header("Cache-Control", "no-store"));
    // A page that went away mid-response is no error of the server's.
    let _ = req.respond(r);
}

/// A bound server: its address, and [`run`](Self::run) to serve.
pub struct Server {
    http: tiny_http::Server,
    session: Arc<Mutex<Session>>,
}

impl Server {
    /// Binds `127.0.0.1:port` (0: any free port).
    pub fn bind(session: Session, port: u16) -> Result<Self, String> {
        let http = tiny_http::Server::http(("127.0.0.1", port))
            .map_err(|e| format!("cannot listen on 127.0.0.1:{port}: {e}"))?;
        Ok(Self {
            http,
            session: Arc::new(Mutex::new(session)),
        })
    }

    /// Where the page is.
    pub fn addr(&self) -> SocketAddr {
        self.http
            .server_addr()
            .to_ip()
            .expect("bound to an IP address")
    }

    /// Serves until the process ends.
    pub fn run(self) {
        for req in self.http.incoming_requests() {
            let path = req.url().split('?').next().unwrap_or("/").to_string();
            let upgrade = req.headers().iter().any(|h| {
                h.field.equiv("Upgrade") && h.value.as_str().eq_ignore_ascii_case("websocket")
            });
            match path.as_str() {
                "/ws" if upgrade => websocket(req, self.session.clone()),
                "/ws" => respond(req, 400, "text/plain", b"/ws takes a WebSocket".to_vec()),
                "/scene.json" => {
                    let body = lock(&self.session).scene().to_string().into_bytes();
                    respond(req, 200, "application/json", body)
                }
                "/inputs.csv" => {
                    let body = lock(&self.session).inputs_csv().into_bytes();
                    respond(req, 200, "text/csv; charset=utf-8", body)
                }
                p if p.starts_with("/mesh/") => {
                    let mut parts = p.trim_start_matches("/mesh/").split('/');
                    let (role, index) = (
                        parts.next().unwrap_or(""),
                        parts.next().and_then(|i| i.parse().ok()),
                    );
                    let found = match index {
                        Some(i) => lock(&self.session).mesh_file(role, i),
                        None => Err(format!("{p}: expected /mesh/<source|target>/<index>")),
                    };
                    match found {
                        Ok((bytes, ext)) => {
                            let ty = if ext == "stl" {
                                "model/stl"
                            } else {
                                "text/plain; charset=utf-8"
                            };
                            respond(req, 200, ty, bytes)
                        }
                        Err(m) => respond(req, 404, "text/plain", m.into_bytes()),
                    }
                }
                p => match ASSETS.iter().find(|a| a.route == p) {
                    Some(a) => respond(req, 200, a.content_type, a.bytes.to_vec()),
                    None => respond(req, 404, "text/plain", format!("no {p} here").into_bytes()),
                },
            }
        }
    }
}

/// The session, even if a connection's thread panicked while holding it: one page's failure
/// must not stop the others (the pipeline keeps whatever state the interrupted step left; the
/// page's Reset starts it again).
fn lock(s: &Mutex<Session>) -> std::sync::MutexGuard<'_, Session> {
    s.lock().unwrap_or_else(|p| p.into_inner())
}

/// Completes the WebSocket handshake (RFC 6455 §4.2.2) and serves the connection on its own
/// thread: the scene first, then one reply per message.
fn websocket(req: tiny_http::Request, session: Arc<Mutex<Session>>) {
    let key = req
        .headers()
        .iter()
        .find(|h| h.field.equiv("Sec-WebSocket-Key"))
        .map(|h| h.value.as_str().to_string());
    let Some(key) = key else {
        return respond(req, 400, "text/plain", b"no Sec-WebSocket-Key".to_vec());
    };
    let accept = tungstenite::handshake::derive_accept_key(key.as_bytes());
    let resp = tiny_http::Response::new_empty(tiny_http::StatusCode(101))
        .with_header(header("Upgrade", "websocket"))
        .with_header(header("Connection", "Upgrade"))
        .with_header(header("Sec-WebSocket-Accept", &accept));
    let stream = req.upgrade("websocket", resp);
    std::thread::spawn(move || {
        let mut ws = WebSocket::from_raw_socket(Stream(stream), Role::Server, None);
        let scene = lock(&session).scene().to_string();
        if ws.send(Message::text(scene)).is_err() {
            return;
        }
        let first = lock(&session)
            .state(&serde_json::Value::Null, 0)
            .to_string();
        if ws.send(Message::text(first)).is_err() {
            return;
        }
        loop {
            match ws.read() {
                Ok(Message::Text(t)) => {
                    let t0 = std::time::Instant::now();
                    let mut reply = lock(&session).handle(t.as_str());
                    // What the server's part of the latency is: the steps and the geometry.
                    reply["server_ms"] = serde_json::json!(t0.elapsed().as_secs_f64() * 1e3);
                    let reply = reply.to_string();
                    if ws.send(Message::text(reply)).is_err() {
                        return;
                    }
                }
                Ok(Message::Close(_)) | Err(_) => return,
                Ok(_) => {}
            }
        }
    });
}

/// tiny_http's upgraded connection as the `Read + Write` stream tungstenite takes.
struct Stream(Box<dyn tiny_http::ReadWrite + Send>);

impl Read for Stream {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.0.read(buf)
    }
}

impl std::io::Write for Stream {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.0.flush()
    }
}
