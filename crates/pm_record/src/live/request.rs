//! A viewer's requests of the Foxglove WebSocket protocol that the live view serves: `subscribe`
//! (subscription ids to channel ids) and `unsubscribe`; anything else is ignored, as the protocol allows
//! a server without the other capabilities. A small JSON reader for those texts.

/// A JSON value (numbers as f64; what the requests hold).
#[derive(Debug, Clone, PartialEq)]
enum Json {
    Null,
    Bool(bool),
    Num(f64),
    Str(String),
    Arr(Vec<Json>),
    Obj(Vec<(String, Json)>),
}

struct Parser<'a> {
    b: &'a [u8],
    at: usize,
    depth: usize,
}

impl Parser<'_> {
    fn ws(&mut self) {
        while self.b.get(self.at).is_some_and(u8::is_ascii_whitespace) {
            self.at += 1;
        }
    }
    fn eat(&mut self, c: u8) -> Option<()> {
        self.ws();
        (self.b.get(self.at) == Some(&c)).then(|| self.at += 1)
    }
    fn string(&mut self) -> Option<String> {
        self.eat(b'"')?;
        let mut s = Vec::new();
        loop {
            let c = *self.b.get(self.at)?;
            self.at += 1;
            match c {
                b'"' => return String::from_utf8(s).ok(),
                b'\\' => {
                    let e = *self.b.get(self.at)?;
                    self.at += 1;
                    match e {
                        b'n' => s.push(b'\n'),
                        b't' => s.push(b'\t'),
                        b'r' => s.push(b'\r'),
                        b'u' => {
                            let hex =
                                std::str::from_utf8(self.b.get(self.at..self.at + 4)?).ok()?;
                            self.at += 4;
                            let ch = char::from_u32(u32::from_str_radix(hex, 16).ok()?)?;
                            s.extend_from_slice(ch.to_string().as_bytes());
                        }
                        other => s.push(other),
                    }
                }
                other => s.push(other),
            }
        }
    }
    fn value(&mut self) -> Option<Json> {
        self.depth += 1;
        if self.depth > 32 {
            return None;
        }
        self.ws();
        let v =
            match *self.b.get(self.at)? {
                b'{' => {
                    self.at += 1;
                    let mut items = Vec::new();
                    if self.eat(b'}').is_none() {
                        loop {
                            let k = self.string()?;
                            self.eat(b':')?;
                            items.push((k, self.value()?));
                            if self.eat(b',').is_none() {
                                self.eat(b'}')?;
                                break;
                            }
                        }
                    }
                    Json::Obj(items)
                }
                b'[' => {
                    self.at += 1;
                    let mut items = Vec::new();
                    if self.eat(b']').is_none() {
                        loop {
                            items.push(self.value()?);
                            if self.eat(b',').is_none() {
                                self.eat(b']')?;
                                break;
                            }
                        }
                    }
                    Json::Arr(items)
                }
                b'"' => Json::Str(self.string()?),
                _ => {
                    let start = self.at;
                    while self.b.get(self.at).is_some_and(|c| {
                        !matches!(c, b',' | b']' | b'}') && !c.is_ascii_whitespace()
                    }) {
                        self.at += 1;
                    }
                    match std::str::from_utf8(&self.b[start..self.at]).ok()? {
                        "null" => Json::Null,
                        "true" => Json::Bool(true),
                        "false" => Json::Bool(false),
                        n => Json::Num(n.parse().ok()?),
                    }
                }
            };
        self.depth -= 1;
        Some(v)
    }
}

fn parse(text: &str) -> Option<Json> {
    let mut p = Parser {
        b: text.as_bytes(),
        at: 0,
        depth: 0,
    };
    let v = p.value()?;
    p.ws();
    (p.at == p.b.len()).then_some(v)
}

impl Json {
    fn get(&self, key: &str) -> Option<&Json> {
        match self {
            Json::Obj(items) => items.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }
    fn u32(&self) -> Option<u32> {
        match *self {
            Json::Num(x) if x >= 0.0 && x <= f64::from(u32::MAX) && x.fract() == 0.0 => {
                Some(x as u32)
            }
            _ => None,
        }
    }
    fn items(&self) -> &[Json] {
        match self {
            Json::Arr(v) => v,
            _ => &[],
        }
    }
}

/// A request of a viewer.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// `(subscription id, channel id)` pairs.
    Subscribe(Vec<(u32, u32)>),
    /// Subscription ids.
    Unsubscribe(Vec<u32>),
    /// Not JSON, or an operation this server does not serve (ignored).
    Other,
}

/// The request in a viewer's text message.
pub fn request(text: &str) -> Request {
    let Some(v) = parse(text) else {
        return Request::Other;
    };
    match v.get("op") {
        Some(Json::Str(op)) if op == "subscribe" => Request::Subscribe(
            v.get("subscriptions")
                .map(Json::items)
                .unwrap_or_default()
                .iter()
                .filter_map(|s| Some((s.get("id")?.u32()?, s.get("channelId")?.u32()?)))
                .collect(),
        ),
        Some(Json::Str(op)) if op == "unsubscribe" => Request::Unsubscribe(
            v.get("subscriptionIds")
                .map(Json::items)
                .unwrap_or_default()
                .iter()
                .filter_map(Json::u32)
                .collect(),
        ),
        _ => Request::Other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subscribe_and_unsubscribe_are_read_and_the_rest_ignored() {
        assert_eq!(
            request(
                r#"{"op": "subscribe", "subscriptions": [{"id": 0, "channelId": 3}, {"id": 7, "channelId": 1}]}"#
            ),
            Request::Subscribe(vec![(0, 3), (7, 1)])
        );
        assert_eq!(
            request(r#"{"op":"unsubscribe","subscriptionIds":[7]}"#),
            Request::Unsubscribe(vec![7])
        );
        assert_eq!(
            request(r#"{"op":"subscribe","subscriptions":[{"id":-1,"channelId":2}]}"#),
            Request::Subscribe(vec![])
        );
        for bad in ["", "{", "[1,2", r#"{"op":"advertise"}"#, &"[".repeat(100)] {
            assert_eq!(request(bad), Request::Other, "{bad}");
        }
    }
}
