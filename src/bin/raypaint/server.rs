//! The HTTP side: the page, the event stream, the picture and `/steer`.
//! Nothing else is served, least of all files from disk: every other
//! path is a 404.

use std::io::{Read, Write};
use std::sync::Arc;

use tiny_http::{Header, Method, Request, Response, Server};

use rayshade::render::Steering;

use crate::steer;
use crate::stream::Live;

const PAGE: &str = include_str!("page.html");
/// Larger `/steer` bodies are refused (a request is a few dozen bytes).
const MAX_BODY: u64 = 4096;

/// Whether the `Host` a request names is this machine (with any port), as
/// it is when the page was opened from the URL raypaint prints.
fn names_this_machine(request: &Request) -> bool {
    request.headers().iter().any(|h| {
        if !h.field.equiv("Host") {
            return false;
        }
        let host = h.value.as_str();
        let name = match host.strip_prefix('[') {
            Some(v6) => v6.split(']').next().unwrap_or(""),
            None => host.split(':').next().unwrap_or(""),
        };
        ["127.0.0.1", "localhost", "::1"]
            .iter()
            .any(|n| n.eq_ignore_ascii_case(name))
    })
}

/// Answers requests until the process ends. On loopback only requests
/// naming this machine are answered, so that a web page elsewhere cannot
/// reach the server by pointing a name of its own at 127.0.0.1.
pub fn serve(server: Server, live: Arc<Live>, steering: Arc<Steering>, loopback: bool) {
    for request in server.incoming_requests() {
        if loopback && !names_this_machine(&request) {
            reply(
                request,
                421,
                "text/plain",
                b"unexpected Host: open the URL raypaint printed\n",
            );
            continue;
        }
        let live = live.clone();
        let steering = steering.clone();
        let url = request.url().to_string();
        let path = url.split('?').next().unwrap_or("");
        match (request.method(), path) {
            (Method::Get, "/events") => {
                // A thread per page: it waits on the page's messages.
                std::thread::spawn(move || events(request, &live));
            }
            (Method::Get | Method::Head, "/" | "/index.html") => {
                reply(request, 200, "text/html; charset=utf-8", PAGE.as_bytes())
            }
            (Method::Get | Method::Head, "/picture.png" | "/picture") => match live.picture() {
                Some(p) => {
                    let disposition = format!("attachment; filename=\"{}\"", p.name);
                    let r = Response::from_data(p.bytes.as_slice())
                        .with_header(header("Content-Type", p.content_type))
                        .with_header(header("Cache-Control", "no-store"))
                        .with_header(header("Content-Disposition", &disposition));
                    let _ = request.respond(r);
                }
                None => reply(request, 404, "text/plain", b"no finished picture yet\n"),
            },
            (Method::Post, "/steer") => steer_request(request, &steering),
            _ => reply(request, 404, "text/plain", b"not found\n"),
        }
    }
}

fn header(name: &str, value: &str) -> Header {
    // Only fixed names and values made here: both are valid ASCII.
    Header::from_bytes(name.as_bytes(), value.as_bytes()).expect("a valid header")
}

fn reply(request: Request, status: u16, content_type: &str, body: &[u8]) {
    let r = Response::from_data(body)
        .with_status_code(status)
        .with_header(header("Content-Type", content_type));
    let _ = request.respond(r);
}

fn steer_request(mut request: Request, steering: &Steering) {
    let mut body = String::new();
    if request
        .as_reader()
        .take(MAX_BODY)
        .read_to_string(&mut body)
        .is_err()
    {
        return reply(request, 400, "text/plain", b"unreadable body\n");
    }
    match steer::parse(&body) {
        Ok(r) => {
            steer::apply(steering, r);
            let _ = request.respond(Response::empty(204));
        }
        Err(e) => reply(request, 400, "text/plain", format!("{e}\n").as_bytes()),
    }
}

/// The Server-Sent Events stream of one page, until it goes away.
fn events(request: Request, live: &Live) {
    let rx = live.subscribe();
    let mut w = request.into_writer();
    let head = "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\n\
                Cache-Control: no-store\r\nConnection: close\r\n\r\n";
    if w.write_all(head.as_bytes())
        .and_then(|()| w.flush())
        .is_err()
    {
        return;
    }
    // Ends when the page has gone (a write fails) or has been dropped for
    // falling behind (the channel closes).
    for m in rx {
        if w.write_all(m.as_bytes()).and_then(|()| w.flush()).is_err() {
            return;
        }
    }
}
