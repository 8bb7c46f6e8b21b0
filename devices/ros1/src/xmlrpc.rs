//! The XML-RPC that the ROS 1 master and slave APIs speak (the XML-RPC specification,
//! xmlrpc.com/spec.md, and the ROS wiki's "ROS/Master_API" and "ROS/Slave_API"): calls and
//! responses over HTTP/1.0 POST, values `int`/`i4`, `boolean`, `string` (also bare text),
//! `double` and `array` — the subset those APIs use (a `struct` is read and skipped as nil).
//! Every ROS API call answers `[code, statusMessage, value]`; code 1 is success.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::time::Duration;

#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Int(i32),
    Bool(bool),
    Str(String),
    Double(f64),
    Array(Vec<Value>),
    /// A value of a kind the ROS APIs do not use here (`struct`, `base64`, `dateTime.iso8601`).
    Other,
}

impl Value {
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Str(s) => Some(s),
            _ => None,
        }
    }
    pub fn as_array(&self) -> Option<&[Value]> {
        match self {
            Value::Array(a) => Some(a),
            _ => None,
        }
    }
}

impl From<&str> for Value {
    fn from(s: &str) -> Value {
        Value::Str(s.into())
    }
}
impl From<i32> for Value {
    fn from(i: i32) -> Value {
        Value::Int(i)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum RpcError {
    #[error("cannot reach {0}: {1}")]
    Connect(String, std::io::Error),
    #[error("{0}: {1}")]
    Io(String, std::io::Error),
    #[error("{0}: not an XML-RPC answer: {1}")]
    Malformed(String, String),
    #[error("{uri} answered {method} with a fault: {why}")]
    Fault { uri: String, method: String, why: String },
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"").replace("&apos;", "'").replace("&amp;", "&")
}

fn write_value(v: &Value, out: &mut String) {
    out.push_str("<value>");
    match v {
        Value::Int(i) => out.push_str(&format!("<i4>{i}</i4>")),
        Value::Bool(b) => out.push_str(&format!("<boolean>{}</boolean>", *b as u8)),
        Value::Str(s) => out.push_str(&format!("<string>{}</string>", escape(s))),
        Value::Double(d) => out.push_str(&format!("<double>{d:?}</double>")),
        Value::Array(a) => {
            out.push_str("<array><data>");
            a.iter().for_each(|v| write_value(v, out));
            out.push_str("</data></array>");
        }
        Value::Other => out.push_str("<string></string>"),
    }
    out.push_str("</value>");
}

pub fn call_body(method: &str, params: &[Value]) -> String {
    let mut s = format!("<?xml version=\"1.0\"?><methodCall><methodName>{}</methodName><params>", escape(method));
    for p in params {
        s.push_str("<param>");
        write_value(p, &mut s);
        s.push_str("</param>");
    }
    s.push_str("</params></methodCall>");
    s
}

pub fn response_body(v: &Value) -> String {
    let mut s = String::from("<?xml version=\"1.0\"?><methodResponse><params><param>");
    write_value(v, &mut s);
    s.push_str("</param></params></methodResponse>");
    s
}

/// A tag or the text between tags.
#[derive(Debug, PartialEq)]
enum Token<'a> {
    Open(&'a str),
    Close(&'a str),
    Empty(&'a str),
    Text(&'a str),
}

fn tokens<'a>(xml: &'a str) -> Result<Vec<Token<'a>>, String> {
    let mut out = Vec::new();
    let mut rest = xml;
    while !rest.is_empty() {
        match rest.find('<') {
            Some(0) => {
                let end = rest.find('>').ok_or("an unclosed tag")?;
                let tag = &rest[1..end];
                rest = &rest[end + 1..];
                if tag.starts_with('?') || tag.starts_with('!') {
                    continue;
                }
                let name = |t: &'a str| t.split_whitespace().next().unwrap_or("");
                if let Some(t) = tag.strip_prefix('/') {
                    out.push(Token::Close(name(t)));
                } else if let Some(t) = tag.strip_suffix('/') {
                    out.push(Token::Empty(name(t)));
                } else {
                    out.push(Token::Open(name(tag)));
                }
            }
            Some(i) => {
                out.push(Token::Text(&rest[..i]));
                rest = &rest[i..];
            }
            None => {
                if !rest.trim().is_empty() {
                    return Err("text after the last tag".into());
                }
                break;
            }
        }
    }
    Ok(out)
}

struct Parser<'a> {
    t: Vec<Token<'a>>,
    at: usize,
}

impl<'a> Parser<'a> {
    /// The next token that is not blank text.
    fn next(&mut self) -> Option<&Token<'a>> {
        while let Some(Token::Text(s)) = self.t.get(self.at) {
            if !s.trim().is_empty() {
                break;
            }
            self.at += 1;
        }
        let t = self.t.get(self.at);
        self.at += 1;
        t
    }
    fn expect_open(&mut self, name: &str) -> Result<(), String> {
        match self.next() {
            Some(Token::Open(n)) if *n == name => Ok(()),
            other => Err(format!("expected <{name}>, found {other:?}")),
        }
    }
    fn expect_close(&mut self, name: &str) -> Result<(), String> {
        match self.next() {
            Some(Token::Close(n)) if *n == name => Ok(()),
            other => Err(format!("expected </{name}>, found {other:?}")),
        }
    }
    /// The text up to `</name>` (empty if none), consuming the close tag.
    fn text_until(&mut self, name: &str) -> Result<String, String> {
        let mut s = String::new();
        if let Some(Token::Text(t)) = self.t.get(self.at) {
            s = unescape(t);
            self.at += 1;
        }
        self.expect_close(name)?;
        Ok(s)
    }
    /// After `<value>`: the value and its `</value>`.
    fn value(&mut self) -> Result<Value, String> {
        // Bare text is a string.
        if let Some(Token::Text(t)) = self.t.get(self.at) {
            if !t.trim().is_empty() || matches!(self.t.get(self.at + 1), Some(Token::Close("value"))) {
                let s = unescape(t);
                self.at += 1;
                self.expect_close("value")?;
                return Ok(Value::Str(s));
            }
        }
        let v = match self.next() {
            Some(Token::Close("value")) => return Ok(Value::Str(String::new())),
            Some(Token::Empty("string")) => Value::Str(String::new()),
            Some(Token::Open(kind)) => {
                let kind = *kind;
                match kind {
                    "int" | "i4" => {
                        let s = self.text_until(kind)?;
                        Value::Int(s.trim().parse().map_err(|_| format!("not an int: `{s}`"))?)
                    }
                    "boolean" => Value::Bool(self.text_until(kind)?.trim() == "1"),
                    "string" => Value::Str(self.text_until(kind)?),
                    "double" => {
                        let s = self.text_until(kind)?;
                        Value::Double(s.trim().parse().map_err(|_| format!("not a double: `{s}`"))?)
                    }
                    "array" => {
                        let mut items = Vec::new();
                        match self.next() {
                            Some(Token::Open("data")) => loop {
                                match self.next() {
                                    Some(Token::Open("value")) => items.push(self.value()?),
                                    Some(Token::Close("data")) => break,
                                    other => return Err(format!("in an array: {other:?}")),
                                }
                            },
                            Some(Token::Empty("data")) => {}
                            other => return Err(format!("expected <data>, found {other:?}")),
                        }
                        self.expect_close("array")?;
                        Value::Array(items)
                    }
                    other => {
                        self.skip_to_close(other)?;
                        Value::Other
                    }
                }
            }
            other => return Err(format!("expected a value, found {other:?}")),
        };
        self.expect_close("value")?;
        Ok(v)
    }
    fn skip_to_close(&mut self, name: &str) -> Result<(), String> {
        let mut depth = 1;
        while depth > 0 {
            match self.next() {
                Some(Token::Open(n)) if *n == name => depth += 1,
                Some(Token::Close(n)) if *n == name => depth -= 1,
                None => return Err(format!("<{name}> never closes")),
                _ => {}
            }
        }
        Ok(())
    }
    fn params(&mut self) -> Result<Vec<Value>, String> {
        let mut out = Vec::new();
        match self.next() {
            Some(Token::Open("params")) => {}
            Some(Token::Empty("params")) => return Ok(out),
            other => return Err(format!("expected <params>, found {other:?}")),
        }
        loop {
            match self.next() {
                Some(Token::Open("param")) => {
                    self.expect_open("value")?;
                    out.push(self.value()?);
                    self.expect_close("param")?;
                }
                Some(Token::Close("params")) => return Ok(out),
                other => return Err(format!("in <params>: {other:?}")),
            }
        }
    }
}

/// A method call: its name and parameters.
pub fn parse_call(xml: &str) -> Result<(String, Vec<Value>), String> {
    let mut p = Parser { t: tokens(xml)?, at: 0 };
    p.expect_open("methodCall")?;
    p.expect_open("methodName")?;
    let name = p.text_until("methodName")?;
    let params = p.params()?;
    Ok((name.trim().to_string(), params))
}

/// A method response: its value, or the fault's text.
pub fn parse_response(xml: &str) -> Result<Result<Value, String>, String> {
    let mut p = Parser { t: tokens(xml)?, at: 0 };
    p.expect_open("methodResponse")?;
    let save = p.at;
    if let Some(Token::Open("fault")) = p.next() {
        return Ok(Err(xml.to_string()));
    }
    p.at = save;
    let mut params = p.params()?;
    if params.len() != 1 {
        return Err(format!("a response holds one value, this one {}", params.len()));
    }
    Ok(Ok(params.remove(0)))
}

/// `http://host:port/` → `host:port`.
pub fn host_port(uri: &str) -> Result<String, String> {
    let rest = uri.strip_prefix("http://").ok_or_else(|| format!("`{uri}` is not an http:// URI"))?;
    let hp = rest.split('/').next().unwrap_or("");
    if !hp.contains(':') {
        return Err(format!("`{uri}` names no port"));
    }
    Ok(hp.to_string())
}

/// One XML-RPC call over HTTP POST; `timeout` bounds connecting and each read.
pub fn call(uri: &str, method: &str, params: &[Value], timeout: Duration) -> Result<Value, RpcError> {
    let hp = host_port(uri).map_err(|e| RpcError::Malformed(uri.into(), e))?;
    let addr = std::net::ToSocketAddrs::to_socket_addrs(&hp.as_str())
        .map_err(|e| RpcError::Connect(uri.into(), e))?
        .next()
        .ok_or_else(|| RpcError::Connect(uri.into(), std::io::ErrorKind::NotFound.into()))?;
    let mut s = TcpStream::connect_timeout(&addr, timeout).map_err(|e| RpcError::Connect(uri.into(), e))?;
    let io = |e| RpcError::Io(uri.into(), e);
    s.set_read_timeout(Some(timeout)).map_err(io)?;
    let body = call_body(method, params);
    let req = format!(
        "POST / HTTP/1.0\r\nHost: {hp}\r\nUser-Agent: cabwipe\r\nContent-Type: text/xml\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    s.write_all(req.as_bytes()).map_err(io)?;
    let (_, text) = read_http(&mut BufReader::new(s)).map_err(io)?;
    match parse_response(&text).map_err(|e| RpcError::Malformed(uri.into(), e))? {
        Ok(v) => Ok(v),
        Err(fault) => Err(RpcError::Fault { uri: uri.into(), method: method.into(), why: fault }),
    }
}

/// Reads one HTTP message: its first line and its body (by `Content-Length`, else to the end).
pub fn read_http<R: Read>(r: &mut BufReader<R>) -> std::io::Result<(String, String)> {
    let mut first = String::new();
    r.read_line(&mut first)?;
    let mut length = None;
    loop {
        let mut l = String::new();
        if r.read_line(&mut l)? == 0 || l.trim().is_empty() {
            break;
        }
        if let Some((k, v)) = l.split_once(':') {
            if k.trim().eq_ignore_ascii_case("content-length") {
                length = v.trim().parse::<usize>().ok();
            }
        }
    }
    let mut body = Vec::new();
    match length {
        Some(n) => {
            body.resize(n, 0);
            r.read_exact(&mut body)?;
        }
        None => {
            r.read_to_end(&mut body)?;
        }
    }
    Ok((first.trim().to_string(), String::from_utf8_lossy(&body).into_owned()))
}

/// What answers calls: the method and its parameters → the answer.
pub type Handler = std::sync::Arc<dyn Fn(&str, &[Value]) -> Value + Send + Sync>;

/// Serves one HTTP XML-RPC request on `s` with `handle` (method, params → the answer).
pub fn serve_one(s: TcpStream, handle: &dyn Fn(&str, &[Value]) -> Value) -> std::io::Result<()> {
    s.set_read_timeout(Some(Duration::from_secs(5)))?;
    let mut r = BufReader::new(s.try_clone()?);
    let (_, body) = read_http(&mut r)?;
    let answer = match parse_call(&body) {
        Ok((m, p)) => handle(&m, &p),
        Err(e) => Value::Array(vec![Value::Int(-1), Value::Str(format!("not an XML-RPC call: {e}")), Value::Int(0)]),
    };
    let body = response_body(&answer);
    let mut w = s;
    write!(
        w,
        "HTTP/1.0 200 OK\r\nServer: cabwipe\r\nContent-Type: text/xml\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )?;
    w.flush()
}

/// Accepts calls on `l` until the process ends, each on its own thread.
pub fn serve(l: TcpListener, handle: Handler) {
    std::thread::Builder::new()
        .name("ros1-xmlrpc".into())
        .spawn(move || {
            for s in l.incoming().flatten() {
                let h = handle.clone();
                let _ = std::thread::Builder::new().name("ros1-xmlrpc-call".into()).spawn(move || {
                    let _ = serve_one(s, &*h);
                });
            }
        })
        .expect("a thread");
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What Python's xmlrpc.client writes (rosmaster's answers), bare strings and all.
    #[test]
    fn a_python_style_response_parses() {
        let xml = "<?xml version='1.0'?>\n<methodResponse>\n<params>\n<param>\n<value><array><data>\n\
                   <value><int>1</int></value>\n<value><string>ok &amp; &lt;done&gt;</string></value>\n\
                   <value><array><data>\n<value>http://127.0.0.1:4000/</value>\n<value><string/></value>\n\
                   </data></array></value>\n</data></array></value>\n</param>\n</params>\n</methodResponse>\n";
        let v = parse_response(xml).unwrap().unwrap();
        assert_eq!(
            v,
            Value::Array(vec![
                Value::Int(1),
                Value::Str("ok & <done>".into()),
                Value::Array(vec![Value::Str("http://127.0.0.1:4000/".into()), Value::Str(String::new())]),
            ])
        );
    }

    #[test]
    fn a_call_reads_back_and_a_fault_is_told() {
        let body = call_body("registerSubscriber", &["/n".into(), Value::Double(0.5), Value::Bool(true)]);
        let (m, p) = parse_call(&body).unwrap();
        assert_eq!(m, "registerSubscriber");
        assert_eq!(p, vec![Value::Str("/n".into()), Value::Double(0.5), Value::Bool(true)]);
        let fault = "<methodResponse><fault><value><struct></struct></value></fault></methodResponse>";
        assert!(parse_response(fault).unwrap().is_err());
        assert!(parse_response("<methodResponse><params>").is_err());
    }
}
