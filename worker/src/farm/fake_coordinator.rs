//! A fake coordinator for the job tasks' tests: plain HTTP/1.1 on a loopback port, one thread per
//! connection, answers from a routing closure, and every request recorded (method, path,
//! authorization, body) so that a test can say what the worker sent and how often.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::{Arc, Mutex};
use std::thread;

/// One request as the fake coordinator received it.
#[derive(Clone, Debug)]
pub struct Request {
    pub method: String,
    pub path: String,
    pub authorization: Option<String>,
    pub body: Vec<u8>,
}

impl Request {
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body).expect("the worker sends JSON")
    }
}

/// An answer: status, content type, body.
pub struct Answer {
    pub status: u16,
    pub content_type: &'static str,
    pub body: Vec<u8>,
}

impl Answer {
    pub fn json(status: u16, body: serde_json::Value) -> Answer {
        Answer { status, content_type: "application/json", body: body.to_string().into_bytes() }
    }

    pub fn csv(text: &str) -> Answer {
        Answer { status: 200, content_type: "text/csv", body: text.as_bytes().to_vec() }
    }
}

type Route = dyn Fn(&Request) -> Answer + Send + Sync;

pub struct FakeCoordinator {
    pub url: String,
    requests: Arc<Mutex<Vec<Request>>>,
}

impl FakeCoordinator {
    /// Listens on a free loopback port; `route` answers every request (it may sleep, to hold a
    /// download open while other requests arrive).
    pub fn start(route: impl Fn(&Request) -> Answer + Send + Sync + 'static) -> FakeCoordinator {
        let listener = TcpListener::bind("127.0.0.1:0").expect("a loopback port");
        let url = format!("http://{}", listener.local_addr().unwrap());
        let requests = Arc::new(Mutex::new(Vec::new()));
        let route: Arc<Route> = Arc::new(route);
        let recorded = Arc::clone(&requests);
        thread::spawn(move || {
            for stream in listener.incoming().flatten() {
                let (route, recorded) = (Arc::clone(&route), Arc::clone(&recorded));
                thread::spawn(move || serve(stream, &*route, &recorded));
            }
        });
        FakeCoordinator { url, requests }
    }

    /// The requests so far whose method and path are these.
    pub fn requests_to(&self, method: &str, path: &str) -> Vec<Request> {
        let requests = self.requests.lock().unwrap();
        requests.iter().filter(|r| r.method == method && r.path == path).cloned().collect()
    }
}

/// One request per connection (`Connection: close`): enough for reqwest, and no framing to get wrong.
fn serve(stream: TcpStream, route: &Route, recorded: &Mutex<Vec<Request>>) {
    let mut reader = BufReader::new(stream.try_clone().expect("the socket clones"));
    let mut line = String::new();
    if reader.read_line(&mut line).is_err() {
        return;
    }
    let mut parts = line.split_whitespace();
    let (method, path) = (parts.next().unwrap_or("").to_string(), parts.next().unwrap_or("").to_string());
    let (mut length, mut authorization) = (0, None);
    loop {
        let mut header = String::new();
        if reader.read_line(&mut header).is_err() || header.trim().is_empty() {
            break;
        }
        let (name, value) = header.split_once(':').unwrap_or((&header, ""));
        match name.trim().to_ascii_lowercase().as_str() {
            "content-length" => length = value.trim().parse().unwrap_or(0),
            "authorization" => authorization = Some(value.trim().to_string()),
            _ => {}
        }
    }
    let mut body = vec![0; length];
    if reader.read_exact(&mut body).is_err() {
        return;
    }
    let request = Request { method, path, authorization, body };
    let answer = route(&request);
    recorded.lock().unwrap().push(request);
    let head = format!(
        "HTTP/1.1 {} X\r\nContent-Type: {}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        answer.status,
        answer.content_type,
        answer.body.len()
    );
    let mut stream = stream;
    let _ = stream.write_all(head.as_bytes()).and_then(|_| stream.write_all(&answer.body));
}
