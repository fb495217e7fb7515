//! `host-trainer decode`: every message and every error of a `candump -L` log.

use std::path::PathBuf;

use anyhow::{Context, Result};
use host_trainer::can::candump::{decode_log, LogEntry};

use super::io::{read, say};

pub const HELP: &str = "Example:
  candump -L vcan0 | host-trainer decode -
  host-trainer decode bus.log";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The log file, or `-` for standard input.
    file: PathBuf,
}

pub fn run(args: &Args) -> Result<()> {
    let text = if args.file.as_os_str() == "-" {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut std::io::stdin(), &mut s)
            .context("cannot read standard input")?;
        s
    } else {
        read(&args.file)?
    };
    let (mut messages, mut errors) = (0, 0);
    for entry in decode_log(&text) {
        match entry {
            LogEntry::Message {
                time,
                id,
                node,
                text,
                ..
            } => {
                messages += 1;
                say!("{time:.6} {id:03X} core {node}: {text}");
            }
            LogEntry::Partial { .. } => {}
            LogEntry::Error { line, reason } => {
                errors += 1;
                say!("line {line}: error: {reason}");
            }
        }
    }
    say!("{messages} messages, {errors} errors");
    Ok(())
}
