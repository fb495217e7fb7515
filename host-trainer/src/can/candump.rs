//! Reading `candump -L` logs (can-utils) and decoding the protocol in them.
//!
//! A log line is `(seconds.micros) interface frame`, where the frame is
//! `ID#DATA` for classic CAN (`ID` 3 hex digits for standard identifiers,
//! `DATA` up to 16 hex digits) or `ID##F DATA` for CAN FD (`F` one hex digit
//! of flags, then up to 128 hex digits). Remote frames (`ID#R`) and extended
//! identifiers are reported as not ours. Every line yields a [`LogEntry`]:
//! a decoded message, a partial segment, or the reason it could not be read.

use std::collections::HashMap;

use protocol::framing::{Progress, Reassembler};
use protocol::id::{parse_id, Kind};
use protocol::message::Message;

/// What one log line held.
#[derive(Debug, Clone, PartialEq)]
pub enum LogEntry {
    /// A complete message: its time, identifier, kind, node and text.
    Message {
        /// Seconds, as logged.
        time: f64,
        /// The identifier.
        id: u16,
        /// The message's kind.
        kind: Kind,
        /// The core's node number.
        node: u8,
        /// The decoded message, `Debug`-printed.
        text: String,
    },
    /// A segment of a message still incomplete.
    Partial {
        /// Seconds, as logged.
        time: f64,
        /// The identifier.
        id: u16,
    },
    /// A line that could not be read or decoded.
    Error {
        /// 1-based line number.
        line: usize,
        /// Why.
        reason: String,
    },
}

fn parse_line(text: &str) -> Result<(f64, u16, Vec<u8>), String> {
    let mut parts = text.split_whitespace();
    let stamp = parts.next().ok_or("empty line")?;
    let time: f64 = stamp
        .strip_prefix('(')
        .and_then(|s| s.strip_suffix(')'))
        .ok_or("timestamp must be (seconds)")?
        .parse()
        .map_err(|_| format!("bad timestamp `{stamp}`"))?;
    let _interface = parts.next().ok_or("missing interface")?;
    let frame = parts.next().ok_or("missing frame")?;
    let (id_text, rest) = frame
        .split_once('#')
        .ok_or_else(|| format!("frame `{frame}` has no `#`"))?;
    if id_text.len() != 3 {
        return Err(format!(
            "identifier `{id_text}` is not a standard 11-bit one"
        ));
    }
    let id = u16::from_str_radix(id_text, 16).map_err(|_| format!("bad identifier `{id_text}`"))?;
    if id > 0x7FF {
        return Err(format!("identifier `{id_text}` exceeds 11 bits"));
    }
    let hex = if let Some(fd) = rest.strip_prefix('#') {
        fd.get(1..).ok_or("CAN FD frame without flags")?
    } else if rest.starts_with('R') {
        return Err("remote frame".into());
    } else {
        rest
    };
    if hex.len() % 2 != 0 {
        return Err(format!("odd number of hex digits in `{hex}`"));
    }
    let data = (0..hex.len() / 2)
        .map(|i| {
            u8::from_str_radix(&hex[2 * i..2 * i + 2], 16)
                .map_err(|_| format!("bad hex in `{hex}`"))
        })
        .collect::<Result<Vec<u8>, String>>()?;
    if data.len() > 64 {
        return Err(format!("{} data bytes exceed CAN FD's 64", data.len()));
    }
    Ok((time, id, data))
}

/// Decodes every line of a `candump -L` log.
pub fn decode_log(text: &str) -> Vec<LogEntry> {
    let mut buffers: HashMap<u16, Reassembler<512>> = HashMap::new();
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line_no = n + 1;
        if line.trim().is_empty() {
            continue;
        }
        let (time, id, data) = match parse_line(line) {
            Ok(v) => v,
            Err(reason) => {
                out.push(LogEntry::Error {
                    line: line_no,
                    reason,
                });
                continue;
            }
        };
        let Some((kind, node)) = parse_id(id) else {
            out.push(LogEntry::Error {
                line: line_no,
                reason: format!("identifier {id:03X} is not one of the protocol's"),
            });
            continue;
        };
        let micros = (time * 1e6) as u64 as u32;
        let r = buffers.entry(id).or_default();
        match r.push(&data, micros) {
            Ok(Progress::Partial) => out.push(LogEntry::Partial { time, id }),
            Ok(Progress::Complete(bytes)) => match Message::decode(kind, bytes) {
                Ok(m) => out.push(LogEntry::Message {
                    time,
                    id,
                    kind,
                    node,
                    text: format!("{m:?}"),
                }),
                Err(e) => out.push(LogEntry::Error {
                    line: line_no,
                    reason: e.to_string(),
                }),
            },
            Err(e) => out.push(LogEntry::Error {
                line: line_no,
                reason: e.to_string(),
            }),
        }
    }
    out
}

/// Writes `frames` (identifier, data) as a `candump -L` log on `interface`,
/// one frame per `period` seconds.
pub fn write_log(frames: &[(u16, Vec<u8>)], interface: &str, period: f64) -> String {
    let mut out = String::new();
    for (i, (id, data)) in frames.iter().enumerate() {
        let hex: String = data.iter().map(|b| format!("{b:02X}")).collect();
        let sep = if data.len() > 8 { "##0" } else { "#" };
        out.push_str(&format!(
            "({:.6}) {interface} {id:03X}{sep}{hex}\n",
            i as f64 * period
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::framing::{segment, CLASSIC_MTU, FD_MTU};
    use protocol::id::can_id;

    fn frames(message: &Message<'_>, mtu: usize) -> Vec<(u16, Vec<u8>)> {
        let mut buf = [0u8; 256];
        let bytes = message.encode(&mut buf).unwrap();
        let mut out = Vec::new();
        segment(bytes, mtu, |f| {
            out.push((can_id(message.kind(), 1), f.to_vec()))
        })
        .unwrap();
        out
    }

    #[test]
    fn decodes_classic_and_fd_logs_including_segmented_messages() {
        let mut all = frames(&Message::Stop, CLASSIC_MTU);
        all.extend(frames(
            &Message::StartRollout {
                rollout: 3,
                ticks: 750,
                seed: 9,
                sigma: 0.5,
            },
            CLASSIC_MTU,
        ));
        all.extend(frames(
            &Message::Observation {
                counter: 1,
                position: [0.1; 3],
                velocity: [0.0; 3],
            },
            FD_MTU,
        ));
        let log = write_log(&all, "vcan0", 0.002);
        assert!(log.contains("vcan0 021#"), "{log}");
        let entries = decode_log(&log);
        let messages: Vec<&str> = entries
            .iter()
            .filter_map(|e| match e {
                LogEntry::Message { text, .. } => Some(text.as_str()),
                _ => None,
            })
            .collect();
        assert_eq!(messages.len(), 3);
        assert_eq!(messages[0], "Stop");
        assert!(messages[1].starts_with("StartRollout { rollout: 3, ticks: 750"));
        assert!(messages[2].starts_with("Observation { counter: 1"));
        assert!(entries
            .iter()
            .any(|e| matches!(e, LogEntry::Partial { .. })));
    }

    #[test]
    fn bad_lines_are_reported_with_their_number() {
        let log = "garbage\n(0.1) can0 12345678#00\n(0.2) can0 020#R\n(0.3) can0 020#0\n(0.4) can0 7F0#00\n(0.5) can0 020#05DEADBEEF00\n";
        let entries = decode_log(log);
        let errors: Vec<(usize, String)> = entries
            .iter()
            .filter_map(|e| match e {
                LogEntry::Error { line, reason } => Some((*line, reason.clone())),
                _ => None,
            })
            .collect();
        assert_eq!(errors.len(), 6, "{errors:?}");
        assert_eq!(errors[0].0, 1);
        assert!(errors[1].1.contains("not a standard"));
        assert!(errors[2].1.contains("remote"));
        assert!(errors[3].1.contains("odd number"));
        assert!(errors[4].1.contains("not one of the protocol's"));
        assert!(errors[5].1.contains("CRC"), "{}", errors[5].1);
    }
}
