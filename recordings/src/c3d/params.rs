//! The parameter section: groups (`POINT`, `ANALOG`, …) and their
//! parameters, each a typed array.
//!
//! The section starts at the block named by the header's first byte: two
//! reserved bytes, the number of blocks, the processor type, then records.
//! A record is a signed name length (0 ends the list; negative means
//! locked), a signed group id (negative: a group; positive: a parameter of
//! that group), the name, and a 16-bit offset from that offset field to the
//! next record (0: the last record). A parameter then has a data type (−1
//! char, 1 byte, 2 int16, 4 float), its dimensions and its data.

use super::format::{Processor, Words, BLOCK};
use super::C3dError;

/// One parameter's raw data.
#[derive(Debug, Clone)]
pub struct Parameter<'a> {
    /// Group name, upper case.
    pub group: String,
    /// Parameter name, upper case.
    pub name: String,
    /// Data type: −1 char, 1 byte, 2 int16, 4 float.
    pub kind: i8,
    /// Dimensions, first varying fastest.
    pub dims: Vec<usize>,
    /// The data, `product(dims) × |kind|` bytes.
    pub data: &'a [u8],
}

/// The parameters of a file, with the processor that wrote them.
#[derive(Debug, Clone)]
pub struct Parameters<'a> {
    /// The file's number format.
    pub words: Words<'a>,
    /// Every parameter, in file order.
    pub list: Vec<Parameter<'a>>,
}

/// Reads the parameter section starting at 1-based block `block`.
pub fn read(data: &[u8], block: u8) -> Result<Parameters<'_>, C3dError> {
    let start = usize::from(block).saturating_sub(1) * BLOCK;
    let head =
        data.get(start..start + 4)
            .filter(|_| block > 0)
            .ok_or(C3dError::ParameterBlock {
                block,
                blocks: data.len() / BLOCK,
            })?;
    let words = Words {
        data,
        processor: Processor::from_code(head[3]).ok_or(C3dError::Processor(head[3]))?,
    };
    // The block count is often wrong in files from some writers; the
    // records' own offsets end the list, bounded by the file.
    let end = data.len();
    let mut groups: Vec<(i8, String)> = Vec::new();
    let mut raw: Vec<(i8, Parameter<'_>)> = Vec::new();
    let mut pos = start + 4;
    let bad = |offset: usize, what: &'static str| C3dError::ParameterRecord { offset, what };
    while let (Some(name_len), Some(id)) = (words.u8(pos), words.u8(pos + 1)) {
        let (name_len, id) = (name_len as i8, id as i8);
        if name_len == 0 || id == 0 {
            break;
        }
        let name_start = pos + 2;
        let name_end = name_start + usize::from(name_len.unsigned_abs());
        let name = data
            .get(name_start..name_end)
            .ok_or(bad(pos, "the name runs past the end of the file"))?;
        let name = String::from_utf8_lossy(name).trim().to_ascii_uppercase();
        let next = words
            .i16(name_end)
            .ok_or(bad(pos, "the record ends before its offset field"))?;
        let body = name_end + 2;
        if id < 0 {
            groups.push((-id, name));
        } else {
            let kind = words.u8(body).ok_or(bad(pos, "no data type"))? as i8;
            if ![-1, 1, 2, 4].contains(&kind) {
                return Err(bad(pos, "data type is not -1, 1, 2 or 4"));
            }
            let ndims = usize::from(words.u8(body + 1).ok_or(bad(pos, "no dimension count"))?);
            let dims: Vec<usize> = data
                .get(body + 2..body + 2 + ndims)
                .ok_or(bad(pos, "the dimensions run past the end of the file"))?
                .iter()
                .map(|&d| usize::from(d))
                .collect();
            let data_start = body + 2 + ndims;
            let past_end = bad(pos, "the data runs past the end of the file");
            let len = dims
                .iter()
                .try_fold(usize::from(kind.unsigned_abs()), |n, &d| n.checked_mul(d))
                .ok_or(past_end.clone())?;
            let bytes = data
                .get(data_start..data_start.saturating_add(len))
                .ok_or(past_end)?;
            raw.push((
                id,
                Parameter {
                    group: String::new(),
                    name,
                    kind,
                    dims,
                    data: bytes,
                },
            ));
        }
        if next <= 0 {
            // 0 marks the last record; a negative offset would loop.
            break;
        }
        pos = name_end + next as usize;
        if pos >= end {
            break;
        }
    }
    let list = raw
        .into_iter()
        .map(|(id, mut p)| {
            p.group = groups
                .iter()
                .find(|(g, _)| *g == id)
                .map(|(_, n)| n.clone())
                .unwrap_or_default();
            p
        })
        .collect();
    Ok(Parameters { words, list })
}

impl<'a> Parameters<'a> {
    /// The parameter `group:name`.
    pub fn get(&self, group: &str, name: &str) -> Option<&Parameter<'a>> {
        self.list
            .iter()
            .find(|p| p.group == group && p.name == name)
    }

    fn value(&self, group: &str, name: &str) -> Result<Option<f64>, C3dError> {
        let Some(p) = self.get(group, name) else {
            return Ok(None);
        };
        let local = Words {
            data: p.data,
            processor: self.words.processor,
        };
        let value = match p.kind {
            1 => local.u8(0).map(f64::from),
            2 => local.i16(0).map(f64::from),
            4 => local.f32(0),
            _ => None,
        };
        value.map(Some).ok_or(C3dError::BadParameter {
            name: format!("{group}:{name}"),
            reason: "is not a number",
        })
    }

    /// The first element of a numeric parameter, if the parameter exists.
    pub fn number(&self, group: &str, name: &str) -> Result<Option<f64>, C3dError> {
        self.value(group, name)
    }

    /// The first element of an integer parameter read as an unsigned word
    /// (C3D writers store counts above 32767 in int16 parameters that way).
    pub fn count(&self, group: &str, name: &str) -> Result<Option<usize>, C3dError> {
        let Some(p) = self.get(group, name) else {
            return Ok(None);
        };
        let local = Words {
            data: p.data,
            processor: self.words.processor,
        };
        let value = match p.kind {
            1 => local.u8(0).map(usize::from),
            2 => local.u16(0).map(usize::from),
            4 => local
                .f32(0)
                .filter(|v| v.is_finite() && *v >= 0.0 && *v < 1e9)
                .map(|v| v as usize),
            _ => None,
        };
        value.map(Some).ok_or(C3dError::BadParameter {
            name: format!("{group}:{name}"),
            reason: "is not a count",
        })
    }

    /// A character parameter as strings: a scalar string, or an array of
    /// fixed-width strings (first dimension the width), trimmed.
    pub fn strings(&self, group: &str, name: &str) -> Result<Option<Vec<String>>, C3dError> {
        let Some(p) = self.get(group, name) else {
            return Ok(None);
        };
        if p.kind != -1 {
            return Err(C3dError::BadParameter {
                name: format!("{group}:{name}"),
                reason: "is not text",
            });
        }
        let width = p.dims.first().copied().unwrap_or(p.data.len()).max(1);
        let texts = p
            .data
            .chunks(width)
            .map(|c| {
                String::from_utf8_lossy(c)
                    .trim_matches(|ch: char| ch == '\0' || ch.is_whitespace())
                    .to_owned()
            })
            .collect();
        Ok(Some(texts))
    }
}
