//! The messages a page sends `crane serve`, each one JSON object with a `type`:
//!
//! | type | fields | what it asks |
//! |---|---|---|
//! | `drive` | `token` (string) | to drive (the token crane serve printed) |
//! | `release` | | to give up driving |
//! | `stick` | `stick`: `[x, y, l]`, each in [-1, 1] | the operator's stick, a fraction of each axis' speed limit (`l` positive lowers); resent while held |
//! | `suppression` | `on` (bool) | sway suppression on or off |
//! | `target` | `to`: `[x, y]` \[m\] | an automatic move of the trolleys there |
//! | `stop` | | a controlled stop |
//! | `reset` | | the crane as the file starts it |
//!
//! Anything else (not JSON, not an object, an unknown type, a missing or ill-typed field, an
//! unknown field) is malformed: [`parse`] says why and the server closes that connection. A
//! value of the right type but out of range (a stick of 2) is well formed; the crane refuses it
//! with a message and the connection stays.

use serde_json::Value;

use super::live::Request;

/// A well-formed message.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum ClientMessage {
    Drive { token: String },
    Release,
    Request(Request),
}

/// The message of `text`, or why it is malformed.
pub(crate) fn parse(text: &str) -> Result<ClientMessage, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| format!("not JSON ({e})"))?;
    let Value::Object(o) = v else { return Err("not a JSON object".into()) };
    let kind = o.get("type").and_then(Value::as_str).ok_or("no string `type`")?;
    let fields: &[&str] = match kind {
        "drive" => &["token"],
        "release" | "stop" | "reset" => &[],
        "stick" => &["stick"],
        "suppression" => &["on"],
        "target" => &["to"],
        other => return Err(format!("unknown type `{}`", shorten(other))),
    };
    if let Some(extra) = o.keys().find(|k| *k != "type" && !fields.contains(&k.as_str())) {
        return Err(format!("`{kind}` has no field `{}`", shorten(extra)));
    }
    let numbers = |key: &str, n: usize| -> Result<Vec<f64>, String> {
        let a = o
            .get(key)
            .and_then(Value::as_array)
            .ok_or(format!("`{kind}` needs `{key}`: an array of {n} numbers"))?;
        if a.len() != n {
            return Err(format!("`{key}` has {} values, {n} needed", a.len()));
        }
        a.iter().map(|x| x.as_f64().ok_or(format!("`{key}` holds a value that is not a number"))).collect()
    };
    Ok(match kind {
        "drive" => ClientMessage::Drive {
            token: o
                .get("token")
                .and_then(Value::as_str)
                .ok_or("`drive` needs `token`: a string")?
                .to_string(),
        },
        "release" => ClientMessage::Release,
        "stop" => ClientMessage::Request(Request::Stop),
        "reset" => ClientMessage::Request(Request::Reset),
        "stick" => {
            let s = numbers("stick", 3)?;
            ClientMessage::Request(Request::Stick([s[0], s[1], s[2]]))
        }
        "suppression" => ClientMessage::Request(Request::Suppression(
            o.get("on").and_then(Value::as_bool).ok_or("`suppression` needs `on`: true or false")?,
        )),
        _ => {
            let t = numbers("to", 2)?;
            ClientMessage::Request(Request::Target([t[0], t[1]]))
        }
    })
}

/// At most 40 characters of a name a page sent, for a message about it.
fn shorten(s: &str) -> String {
    let mut out: String = s.chars().take(40).collect();
    if out.len() < s.len() {
        out.push('…');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_message_parses_to_its_request() {
        assert_eq!(
            parse(r#"{"type":"drive","token":"ab"}"#),
            Ok(ClientMessage::Drive { token: "ab".into() })
        );
        assert_eq!(parse(r#"{"type":"release"}"#), Ok(ClientMessage::Release));
        assert_eq!(
            parse(r#"{"type":"stick","stick":[0.5,-1,0]}"#),
            Ok(ClientMessage::Request(Request::Stick([0.5, -1.0, 0.0])))
        );
        assert_eq!(
            parse(r#"{"type":"suppression","on":false}"#),
            Ok(ClientMessage::Request(Request::Suppression(false)))
        );
        assert_eq!(
            parse(r#"{"type":"target","to":[0.3,0.2]}"#),
            Ok(ClientMessage::Request(Request::Target([0.3, 0.2])))
        );
        assert_eq!(parse(r#"{"type":"stop"}"#), Ok(ClientMessage::Request(Request::Stop)));
        assert_eq!(parse(r#"{"type":"reset"}"#), Ok(ClientMessage::Request(Request::Reset)));
    }

    #[test]
    fn a_malformed_message_says_what_is_wrong() {
        for (text, says) in [
            ("stick", "not JSON"),
            ("[1,2]", "not a JSON object"),
            (r#"{"stick":[0,0,0]}"#, "no string `type`"),
            (r#"{"type":"jump"}"#, "unknown type `jump`"),
            (r#"{"type":"stick"}"#, "needs `stick`"),
            (r#"{"type":"stick","stick":[0,0]}"#, "2 values, 3 needed"),
            (r#"{"type":"stick","stick":[0,"a",0]}"#, "not a number"),
            (r#"{"type":"stop","now":true}"#, "no field `now`"),
            (r#"{"type":"suppression","on":1}"#, "true or false"),
            (r#"{"type":"drive","token":5}"#, "a string"),
        ] {
            match parse(text) {
                Err(m) => assert!(m.contains(says), "{text}: {m}"),
                Ok(m) => panic!("{text} parsed as {m:?}"),
            }
        }
    }

    #[test]
    fn an_out_of_range_stick_is_well_formed() {
        // The crane refuses it with a message; the connection stays.
        assert_eq!(
            parse(r#"{"type":"stick","stick":[2,0,0]}"#),
            Ok(ClientMessage::Request(Request::Stick([2.0, 0.0, 0.0])))
        );
    }
}
