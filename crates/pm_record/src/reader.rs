//! Reading a recording back (what `pm_axis.recording.read` calls): the file's records in order, the chunks
//! decompressed (zstd, or uncompressed), the JSON messages of the pm-axis topics parsed into one column per
//! field, the metadata, and whether the file is complete. A file cut short (a killed run) is read up to
//! its last whole record; a chunk that is cut short ends the reading there. A whole chunk that is
//! damaged (its CRC-32 does not match, it does not decompress, or it declares an absurd size, which is
//! refused before anything is allocated) is an error naming it.

use crate::file::RecordError;
use crate::topics::{Kind, TOPICS};
use std::collections::BTreeMap;

const OP_FOOTER: u8 = 0x02;
const OP_CHANNEL: u8 = 0x04;
const OP_MESSAGE: u8 = 0x05;
const OP_CHUNK: u8 = 0x06;
const OP_METADATA: u8 = 0x0C;

/// The most fields a topic has.
pub const MAX_FIELDS: usize = 16;

/// The values of one field, in message order.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// Numbers (NaN for null).
    Number(Vec<f64>),
    /// Whole numbers.
    Integer(Vec<i64>),
    /// Flags.
    Boolean(Vec<bool>),
    /// Texts (None for null).
    Text(Vec<Option<String>>),
}

impl Column {
    fn of(kind: Kind) -> Self {
        match kind {
            Kind::Number => Column::Number(Vec::new()),
            Kind::Integer => Column::Integer(Vec::new()),
            Kind::Boolean => Column::Boolean(Vec::new()),
            Kind::Text => Column::Text(Vec::new()),
        }
    }

    /// Its length.
    pub fn len(&self) -> usize {
        match self {
            Column::Number(v) => v.len(),
            Column::Integer(v) => v.len(),
            Column::Boolean(v) => v.len(),
            Column::Text(v) => v.len(),
        }
    }

    /// True when it holds no value.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A recording as read.
#[derive(Debug, Default)]
pub struct Contents {
    /// Per topic index of [`TOPICS`]: one column per field, in the topic's field order.
    pub columns: Vec<Vec<Column>>,
    /// Every channel's topic, pm-axis's or not.
    pub channels: Vec<String>,
    /// The Metadata records by name.
    pub metadata: BTreeMap<String, Vec<(String, String)>>,
    /// True when the footer was reached (a clean end).
    pub complete: bool,
}

/// The largest uncompressed chunk a reader accepts, bytes (pm-axis writes about a second of a run, a
/// few MB).
const MAX_CHUNK: u64 = 1 << 30;
/// The largest compression ratio a zstd chunk may declare (pm-axis's JSON compresses about tenfold).
const MAX_RATIO: u64 = 1024;

struct Cursor<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len())?;
        let s = &self.b[self.at..end];
        self.at = end;
        Some(s)
    }
    fn u16(&mut self) -> Option<u16> {
        Some(u16::from_le_bytes(self.take(2)?.try_into().ok()?))
    }
    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    fn str(&mut self) -> Option<String> {
        let n = self.u32()? as usize;
        Some(String::from_utf8_lossy(self.take(n)?).into_owned())
    }
    fn map(&mut self) -> Option<Vec<(String, String)>> {
        let n = self.u32()? as usize;
        let mut inner = Cursor {
            b: self.take(n)?,
            at: 0,
        };
        let mut out = Vec::new();
        while inner.at < inner.b.len() {
            out.push((inner.str()?, inner.str()?));
        }
        Some(out)
    }
    /// The next record `(opcode, content)`, None at the end or where the file is cut short.
    fn record(&mut self) -> Option<(u8, &'a [u8])> {
        let op = *self.take(1)?.first()?;
        let n = usize::try_from(self.u64()?).ok()?;
        Some((op, self.take(n)?))
    }
}

struct State {
    out: Contents,
    /// Why reading stopped at a whole but damaged chunk (a CRC that does not match, an absurd size).
    damaged: Option<String>,
    /// Channel id -> index of its topic in [`TOPICS`] (None: not a pm-axis topic).
    topic_of: BTreeMap<u16, Option<usize>>,
}

impl State {
    /// Handles one record; false where reading must stop (a damaged chunk).
    fn record(&mut self, op: u8, content: &[u8]) -> bool {
        let mut c = Cursor { b: content, at: 0 };
        match op {
            OP_CHANNEL => {
                let parsed = (|| Some((c.u16()?, c.u16()?, c.str()?)))();
                if let Some((id, _schema, topic)) = parsed {
                    self.topic_of
                        .insert(id, TOPICS.iter().position(|t| t.name == topic));
                    self.out.channels.push(topic);
                }
                true
            }
            OP_MESSAGE => {
                if let (Some(id), Some(_), Some(_), Some(_)) = (c.u16(), c.u32(), c.u64(), c.u64())
                {
                    if let Some(Some(t)) = self.topic_of.get(&id) {
                        parse_message(&content[c.at..], *t, &mut self.out.columns[*t]);
                    }
                }
                true
            }
            OP_CHUNK => self.chunk(&mut c),
            OP_METADATA => {
                if let (Some(name), Some(map)) = (c.str(), c.map()) {
                    self.out.metadata.insert(name, map);
                }
                true
            }
            OP_FOOTER => {
                self.out.complete = true;
                true
            }
            _ => true,
        }
    }

    fn chunk(&mut self, c: &mut Cursor<'_>) -> bool {
        let parsed = (|| {
            let (_start, _end, size) = (c.u64()?, c.u64()?, c.u64()?);
            let (crc, compression) = (c.u32()?, c.str()?);
            let n = usize::try_from(c.u64()?).ok()?;
            Some((size, crc, compression, c.take(n)?))
        })();
        let Some((size, crc, compression, data)) = parsed else {
            return false;
        };
        // A whole chunk that declares more than it can hold is refused before anything is allocated.
        let bound = (data.len() as u64)
            .saturating_mul(MAX_RATIO)
            .saturating_add(1 << 20);
        if size > MAX_CHUNK || (compression == "zstd" && size > bound) {
            self.damaged = Some(format!(
                "is damaged: a chunk declares {size} bytes uncompressed from {} compressed",
                data.len()
            ));
            return false;
        }
        let records = match compression.as_str() {
            "" => data.to_vec(),
            "zstd" => match usize::try_from(size)
                .ok()
                .and_then(|n| zstd::bulk::decompress(data, n).ok())
            {
                Some(r) => r,
                None => {
                    self.damaged = Some("is damaged: a chunk does not decompress".into());
                    return false;
                }
            },
            // A compression pm-axis does not write: another program's file (its channels tell).
            _ => return true,
        };
        if crc != 0 && crate::crc32::crc32(&records) != crc {
            self.damaged = Some(format!(
                "is damaged: a chunk's CRC-32 does not match its records ({crc:#010x} written, {:#010x} read)",
                crate::crc32::crc32(&records)
            ));
            return false;
        }
        let mut inner = Cursor { b: &records, at: 0 };
        while let Some((op, content)) = inner.record() {
            if !self.record(op, content) {
                return false;
            }
        }
        true
    }
}

/// Parses a flat JSON object of pm-axis's writer into the topic's columns (a field missing from the
/// message gets NaN / 0 / false / None, so every column keeps one value per message).
fn parse_message(data: &[u8], topic: usize, cols: &mut [Column]) {
    let fields = TOPICS[topic].fields;
    let text = String::from_utf8_lossy(data);
    // At most MAX_FIELDS fields per topic (checked by the topics' test).
    let mut seen = [false; MAX_FIELDS];
    let body = text.trim().trim_start_matches('{').trim_end_matches('}');
    for item in split_items(body) {
        let Some((k, v)) = item.split_once(':') else {
            continue;
        };
        let key = k.trim().trim_matches('"');
        let Some(i) = fields.iter().position(|f| f.name == key) else {
            continue;
        };
        if i >= MAX_FIELDS || seen[i] {
            continue;
        }
        seen[i] = true;
        push(&mut cols[i], Some(v.trim()));
    }
    for (i, col) in cols.iter_mut().enumerate() {
        if !seen.get(i).copied().unwrap_or(true) {
            push(col, None);
        }
    }
}

/// The `key:value` items of an object's body (commas inside strings kept).
fn split_items(body: &str) -> impl Iterator<Item = &str> {
    let mut in_str = false;
    let mut rest = Some(body);
    std::iter::from_fn(move || {
        let s = rest?;
        for (i, ch) in s.char_indices() {
            match ch {
                '"' => in_str = !in_str,
                ',' if !in_str => {
                    rest = Some(&s[i + 1..]);
                    return Some(&s[..i]);
                }
                _ => {}
            }
        }
        rest = None;
        Some(s)
    })
}

fn push(col: &mut Column, v: Option<&str>) {
    let v = v.filter(|s| *s != "null");
    match col {
        Column::Number(c) => c.push(v.and_then(|s| s.parse().ok()).unwrap_or(f64::NAN)),
        Column::Integer(c) => c.push(v.and_then(|s| s.parse().ok()).unwrap_or(0)),
        Column::Boolean(c) => c.push(v == Some("true")),
        Column::Text(c) => c.push(v.map(|s| s.trim_matches('"').to_string())),
    }
}

/// Reads the recording in `bytes` (a whole file). Errors only for a file that is not MCAP; anything else
/// (another program's file, a truncated one) is for the caller to judge from the [`Contents`].
pub fn read(bytes: &[u8]) -> Result<Contents, RecordError> {
    if bytes.len() < 8 || &bytes[..8] != crate::mcap::MAGIC {
        return Err(RecordError("is not an MCAP file".into()));
    }
    let mut st = State {
        out: Contents {
            columns: TOPICS
                .iter()
                .map(|t| t.fields.iter().map(|f| Column::of(f.kind)).collect())
                .collect(),
            ..Contents::default()
        },
        topic_of: BTreeMap::new(),
        damaged: None,
    };
    let mut c = Cursor { b: bytes, at: 8 };
    while let Some((op, content)) = c.record() {
        if !st.record(op, content) {
            break;
        }
        if op == OP_FOOTER {
            // Complete only with the closing magic after the footer, whole: a file missing even its
            // last byte was cut short.
            st.out.complete = &c.b[c.at..] == crate::mcap::MAGIC;
            break;
        }
    }
    if let Some(why) = st.damaged {
        return Err(RecordError(why));
    }
    // A cut-short record or chunk before the footer: the file is truncated.
    Ok(st.out)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_fits_the_parser() {
        assert!(TOPICS.iter().all(|t| t.fields.len() <= MAX_FIELDS));
    }

    #[test]
    fn a_message_fills_every_column_and_null_reads_as_missing() {
        let t = TOPICS
            .iter()
            .position(|t| t.name == "/pm_axis/supervisor")
            .unwrap();
        let mut cols: Vec<Column> = TOPICS[t]
            .fields
            .iter()
            .map(|f| Column::of(f.kind))
            .collect();
        parse_message(
            br#"{"t":0.5,"level":3,"safe":true,"reason":"stopped","action":null}"#,
            t,
            &mut cols,
        );
        parse_message(br#"{"t":1e-3,"safe":false}"#, t, &mut cols);
        assert_eq!(cols[0], Column::Number(vec![0.5, 1e-3]));
        assert_eq!(cols[1], Column::Integer(vec![3, 0]));
        assert_eq!(cols[2], Column::Boolean(vec![true, false]));
        assert_eq!(cols[3], Column::Text(vec![Some("stopped".into()), None]));
        assert_eq!(cols[4], Column::Text(vec![None, None]));
    }

    #[test]
    fn a_file_missing_its_last_byte_is_not_complete() {
        let mut w = crate::mcap::McapWriter::new(Vec::new(), "test").unwrap();
        w.metadata("pm_axis.run", &[("version", "0")]).unwrap();
        let whole = w.finish().unwrap();
        assert!(read(&whole).unwrap().complete);
        assert!(!read(&whole[..whole.len() - 1]).unwrap().complete);
        let mut longer = whole.clone();
        longer.push(0);
        assert!(!read(&longer).unwrap().complete);
    }

    #[test]
    fn anything_but_mcap_is_refused() {
        assert!(read(b"hello world, not mcap").is_err());
        let c = read(crate::mcap::MAGIC).unwrap();
        assert!(!c.complete && c.channels.is_empty());
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::panic)]
mod damage {
    use super::read;
    use crate::mcap::McapWriter;

    /// A file of one chunk with one message, and the offset of its chunk record.
    fn file() -> (Vec<u8>, usize) {
        let mut w = McapWriter::new(Vec::new(), "test").unwrap();
        let id = w
            .add_channel("/pm_axis/command", "pm_axis.Command", "jsonschema", "{}")
            .unwrap();
        w.message(id, 1, br#"{"t":0.0,"s_l":0.5,"s_r":-0.5}"#)
            .unwrap();
        let b = w.finish().unwrap();
        // The records from the magic on: opcode, u64 length, content; the first chunk's offset.
        let mut at = 8;
        while b[at] != 0x06 {
            let n = u64::from_le_bytes(b[at + 1..at + 9].try_into().unwrap()) as usize;
            at += 9 + n;
        }
        (b, at)
    }

    #[test]
    fn a_clean_file_reads_and_a_damaged_chunk_is_an_error_not_an_allocation() {
        let (b, at) = file();
        assert!(read(&b).unwrap().complete);
        // The declared uncompressed size (after opcode, length, start and end): 64 GiB.
        let mut huge = b.clone();
        huge[at + 25..at + 33].copy_from_slice(&(64u64 << 30).to_le_bytes());
        let e = read(&huge).unwrap_err().0;
        assert!(e.contains("declares 68719476736 bytes"), "{e}");
        // The chunk's CRC.
        let mut bad = b.clone();
        bad[at + 33] ^= 0xFF;
        let e = read(&bad).unwrap_err().0;
        assert!(e.contains("CRC-32 does not match"), "{e}");
    }
}
