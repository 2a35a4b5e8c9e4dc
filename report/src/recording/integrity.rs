//! How a recording ends — complete, truncated or corrupt — and the walk over its records that
//! finds out, with the byte offset of every record.
//!
//! Why its own walk rather than the `mcap` crate's linear reader: that reader reports a torn
//! tail, a flipped byte and a bad length alike as "an error after N records", without where.
//! Tools that act on a recording must tell them apart: a logger that was killed leaves a file
//! whose every record is whole up to a last, cut one (nothing is wrong with what is there);
//! damage before the end means the data cannot be trusted without saying so.
//!
//! The checks, in file order: the start magic; each record's opcode (0x01–0x0F, or ≥ 0x80 for
//! private records) and length; a chunk's header against its record length, its
//! decompression and its CRC, then the records inside it; the data section's CRC at its
//! data-end record; the summary section's CRC at the footer; the end magic after it. A record
//! whose length runs past the end of the file is a torn tail, unless the file ends with the
//! end magic (then the length is damaged) or it is a chunk or message index whose own header
//! disagrees with that length. A footer needs a data-end record before it.
//!
//! In [`ReadMode::Salvage`] a damaged region is skipped: a chunk whose framing is whole is
//! skipped as a unit; after damaged framing, reading resumes at the next byte where a chunk
//! whose header agrees with its length starts (its CRC then decides).

use mcap::records::{Record, op};
use std::borrow::Cow;
use std::io::Read;

/// Where and why a recording is damaged.
#[derive(Clone, Debug, PartialEq)]
pub struct Damage {
    /// Byte offset in the file of the damaged record (for a CRC over a section: of the record
    /// holding that CRC).
    pub at_byte: u64,
    /// What is wrong, for people. Never quotes the file's bytes.
    pub reason: String,
}

/// How a recording ends: the one classification `hilrig export`, `report`, `replay` and
/// `identify` act on.
#[derive(Clone, Debug, PartialEq)]
pub enum FileEnd {
    /// Footer and end magic present, every record whole and every CRC matching.
    Complete,
    /// A torn tail: the file ends inside a record (a killed logger, a half-copied file);
    /// every record before `at_byte` is whole and was read.
    Truncated {
        /// Byte offset where the cut record starts (the file's size when it ends between
        /// records).
        at_byte: u64,
        /// Where the file ends, for people.
        reason: String,
    },
    /// Bad data before the end: a CRC mismatch, an impossible opcode or length, a chunk that
    /// does not decompress. Only a salvage read returns a recording with this end (the first
    /// damage); a strict read refuses the file.
    Corrupt(Damage),
}

/// How to treat damage before the end of a file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ReadMode {
    /// Refuse a corrupt file (a torn tail is read up to the cut).
    #[default]
    Strict,
    /// Skip damaged regions and read what is intact (`--salvage`).
    Salvage,
}

/// What a salvage read skipped.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Skipped {
    /// Damaged regions skipped.
    pub regions: u64,
    /// Bytes of the file in them.
    pub bytes: u64,
    /// The first damages, in file order (at most [`Skipped::KEPT`]).
    pub first: Vec<Damage>,
}

impl Skipped {
    /// How many damages [`Skipped::first`] keeps.
    pub const KEPT: usize = 8;
}

/// Receives the records of the data section in file order, and hears of each damage.
pub(super) trait Visit {
    /// A schema, channel, message or metadata record (chunks are opened).
    fn record(&mut self, record: Record<'_>);
    /// Damage was found (salvage); records after it follow.
    fn damaged(&mut self);
}

/// What [`walk`] found.
pub(super) struct Walked {
    /// The classification; `Corrupt` with the first damage when there was any.
    pub end: FileEnd,
    /// How the part read last ended, when it differs from `end` (a salvaged file with a torn
    /// tail as well).
    pub tail: Option<FileEnd>,
    /// Salvage: what was skipped.
    pub skipped: Skipped,
}

/// Opcode and length bytes in front of each record.
const RECORD_HEAD: usize = 9;
/// A footer record whole: head, summary start, summary offset start, summary CRC.
const FOOTER_RECORD: usize = RECORD_HEAD + 20;
/// Largest uncompressed chunk believed, bytes (the logger writes 64 KiB ones).
const MAX_CHUNK_BYTES: u64 = 256 << 20;

/// Walks `bytes` (which start with the MCAP magic) and hands `visit` every data record.
pub(super) fn walk<V: Visit>(bytes: &[u8], mode: ReadMode, visit: &mut V) -> Walked {
    let mut w = Walker {
        bytes,
        mode,
        visit,
        skipped: Skipped::default(),
        first_damage: None,
        data_ended: false,
        has_end: ends_with_magic(bytes),
    };
    let tail = w.run();
    let end = match w.first_damage.take() {
        Some(d) => FileEnd::Corrupt(d),
        None => tail.clone(),
    };
    Walked {
        tail: (end != tail && !matches!(tail, FileEnd::Corrupt(_))).then_some(tail),
        end,
        skipped: w.skipped,
    }
}

enum Step {
    /// The next record starts here.
    Next(usize),
    /// The file ended this way.
    End(FileEnd),
    /// The record at `at` is damaged; reading can resume at `resume` when its framing is whole.
    Damaged {
        at: usize,
        reason: String,
        resume: Option<usize>,
    },
}

struct Walker<'a, V> {
    bytes: &'a [u8],
    mode: ReadMode,
    visit: &'a mut V,
    skipped: Skipped,
    first_damage: Option<Damage>,
    data_ended: bool,
    has_end: bool,
}

impl<V: Visit> Walker<'_, V> {
    fn run(&mut self) -> FileEnd {
        let mut pos = mcap::MAGIC.len();
        loop {
            match self.step(pos) {
                Step::Next(next) => pos = next,
                Step::End(end) => return end,
                Step::Damaged { at, reason, resume } => {
                    let damage = Damage {
                        at_byte: at as u64,
                        reason,
                    };
                    if self.mode == ReadMode::Strict {
                        return FileEnd::Corrupt(damage);
                    }
                    self.note(damage);
                    let resume = resume.or_else(|| self.resync(at + 1));
                    let until = resume.unwrap_or(self.bytes.len());
                    self.skipped.bytes += (until - at) as u64;
                    match resume {
                        Some(next) => pos = next,
                        None => {
                            return FileEnd::Corrupt(Damage {
                                at_byte: at as u64,
                                reason: "nothing readable follows".to_string(),
                            });
                        }
                    }
                }
            }
        }
    }

    fn note(&mut self, damage: Damage) {
        self.skipped.regions += 1;
        if self.skipped.first.len() < Skipped::KEPT {
            self.skipped.first.push(damage.clone());
        }
        self.first_damage.get_or_insert(damage);
        self.visit.damaged();
    }

    /// Reads the record at `pos`.
    fn step(&mut self, pos: usize) -> Step {
        let bytes = self.bytes;
        let rest = bytes.len() - pos;
        if rest == 0 {
            return self.torn(
                pos,
                "the file ends after a whole record, without its footer",
            );
        }
        if rest < RECORD_HEAD {
            return self.torn(
                pos,
                "the file ends inside the opcode and length of a record",
            );
        }
        let opcode = bytes[pos];
        let length = u64_at(bytes, pos + 1);
        if opcode == 0 || (0x10..0x80).contains(&opcode) {
            return damaged(
                pos,
                format!("impossible record opcode 0x{opcode:02x}"),
                None,
            );
        }
        let body_start = pos + RECORD_HEAD;
        if length > (bytes.len() - body_start) as u64 {
            if let Some(reason) = frame_mismatch(opcode, &bytes[body_start..], length) {
                return damaged(pos, reason, None);
            }
            let what = record_name(opcode);
            return self.torn(
                pos,
                &format!("the file ends inside a {what} of {length} bytes that starts there"),
            );
        }
        let end = body_start + length as usize;
        let body = &bytes[body_start..end];
        let result = match opcode {
            op::CHUNK => return self.chunk(pos, body, end),
            op::DATA_END => self.data_end(pos, body),
            op::FOOTER => return self.footer(pos, body, end),
            _ => self.plain(opcode, body),
        };
        match result {
            Ok(()) => Step::Next(end),
            Err(reason) => damaged(pos, reason, Some(end)),
        }
    }

    /// The file ends at `pos` inside (or before) a record: a torn tail, unless the file has
    /// its end (then what looked like a cut is a damaged length).
    fn torn(&self, pos: usize, reason: &str) -> Step {
        if self.has_end {
            return damaged(
                pos,
                format!(
                    "{reason}, yet the file ends with the end magic: a record length is \
                     damaged"
                ),
                None,
            );
        }
        Step::End(FileEnd::Truncated {
            at_byte: pos as u64,
            reason: reason.to_string(),
        })
    }

    /// A record outside chunks: parsed, and handed on while in the data section.
    fn plain(&mut self, opcode: u8, body: &[u8]) -> Result<(), String> {
        if opcode == op::ATTACHMENT {
            return Ok(()); // not in a recording, and its parser panics on some damage
        }
        let record = mcap::parse_record(opcode, body)
            .map_err(|_| format!("a {} that cannot be parsed", record_name(opcode)))?;
        if !self.data_ended {
            self.visit.record(record);
        }
        Ok(())
    }

    fn chunk(&mut self, pos: usize, body: &[u8], end: usize) -> Step {
        let Some(header) = ChunkHeader::parse(body) else {
            return damaged(
                pos,
                "a chunk whose header cannot be parsed".to_string(),
                None,
            );
        };
        if let Some(reason) = header.length_mismatch(body.len() as u64) {
            return damaged(pos, reason, None);
        }
        match self.open_chunk(&header, &body[header.len..]) {
            Ok(()) => Step::Next(end),
            Err(reason) => damaged(pos, format!("a chunk {reason}"), Some(end)),
        }
    }

    /// Decompresses and checks a chunk's records, then hands them on.
    fn open_chunk(&mut self, header: &ChunkHeader, data: &[u8]) -> Result<(), String> {
        let size = header.uncompressed_size;
        if size > MAX_CHUNK_BYTES {
            return Err(format!("that claims {size} bytes uncompressed"));
        }
        let records: Cow<'_, [u8]> = match header.compression.as_str() {
            "" => Cow::Borrowed(data),
            "zstd" => Cow::Owned(unzstd(data, size)?),
            other => return Err(format!("compressed with {}", compression_name(other))),
        };
        if records.len() as u64 != size {
            return Err(format!(
                "that decompresses to {} bytes, not the {size} its header says",
                records.len()
            ));
        }
        if header.crc != 0 && crc32fast::hash(&records) != header.crc {
            return Err("whose CRC does not match its data".to_string());
        }
        self.chunk_records(&records)
    }

    fn chunk_records(&mut self, records: &[u8]) -> Result<(), String> {
        let mut p = 0;
        while p < records.len() {
            if records.len() - p < RECORD_HEAD {
                return Err(format!(
                    "whose records end inside a record head at byte {p}"
                ));
            }
            let opcode = records[p];
            let length = u64_at(records, p + 1);
            let start = p + RECORD_HEAD;
            if length > (records.len() - start) as u64 {
                return Err(format!(
                    "whose record at byte {p} runs past the chunk's end"
                ));
            }
            let end = start + length as usize;
            let record = mcap::parse_record(opcode, &records[start..end]).map_err(|_| {
                format!("whose {} at byte {p} cannot be parsed", record_name(opcode))
            })?;
            match record {
                Record::Schema { .. } | Record::Channel(_) | Record::Message { .. } => {
                    self.visit.record(record)
                }
                Record::Unknown { opcode, .. } if opcode >= 0x80 => {}
                _ => {
                    return Err(format!(
                        "that holds a {} (chunks hold schemas, channels and messages)",
                        record_name(opcode)
                    ));
                }
            }
            p = end;
        }
        Ok(())
    }

    /// The data-end record: the data section's CRC (of every byte before this record).
    fn data_end(&mut self, pos: usize, body: &[u8]) -> Result<(), String> {
        self.data_ended = true;
        let Ok(Record::DataEnd(d)) = mcap::parse_record(op::DATA_END, body) else {
            return Err("a data-end record that cannot be parsed".to_string());
        };
        // After damage was skipped, the CRC cannot match and says nothing new.
        if d.data_section_crc != 0
            && self.first_damage.is_none()
            && crc32fast::hash(&self.bytes[..pos]) != d.data_section_crc
        {
            return Err(
                "the data section's CRC, kept here, does not match: a record before \
                        this byte is damaged"
                    .to_string(),
            );
        }
        Ok(())
    }

    /// The footer: the summary section's CRC, then the end magic and nothing after it.
    fn footer(&mut self, pos: usize, body: &[u8], end: usize) -> Step {
        let Ok(Record::Footer(footer)) = mcap::parse_record(op::FOOTER, body) else {
            return damaged(pos, "a footer that cannot be parsed".to_string(), None);
        };
        if !self.data_ended {
            return damaged(
                pos,
                "a footer without a data-end record before it".to_string(),
                None,
            );
        }
        if footer.summary_crc != 0 {
            let start = match footer.summary_start {
                0 => pos,
                s => s as usize,
            };
            // Covered: the summary section and the footer up to its CRC field.
            let covered_end = pos + RECORD_HEAD + 16;
            if start > pos || crc32fast::hash(&self.bytes[start..covered_end]) != footer.summary_crc
            {
                return damaged(
                    pos,
                    "the footer's summary CRC does not match the summary section".to_string(),
                    None,
                );
            }
        }
        let tail = &self.bytes[end..];
        if tail == mcap::MAGIC {
            Step::End(FileEnd::Complete)
        } else if tail.len() < mcap::MAGIC.len() && mcap::MAGIC.starts_with(tail) {
            Step::End(FileEnd::Truncated {
                at_byte: end as u64,
                reason: "the file ends inside its end magic".to_string(),
            })
        } else {
            damaged(
                end,
                "the footer is not followed by the end magic alone".to_string(),
                None,
            )
        }
    }

    /// The next byte after `from` where a chunk whose header agrees with its length starts.
    fn resync(&self, from: usize) -> Option<usize> {
        let bytes = self.bytes;
        (from..bytes.len().saturating_sub(RECORD_HEAD)).find(|&p| {
            if bytes[p] != op::CHUNK {
                return false;
            }
            let length = u64_at(bytes, p + 1);
            let body_start = p + RECORD_HEAD;
            if length > (bytes.len() - body_start) as u64 {
                return false;
            }
            let body = &bytes[body_start..body_start + length as usize];
            ChunkHeader::parse(body).is_some_and(|h| {
                h.length_mismatch(length).is_none() && matches!(h.compression.as_str(), "" | "zstd")
            })
        })
    }
}

fn damaged(at: usize, reason: String, resume: Option<usize>) -> Step {
    Step::Damaged { at, reason, resume }
}

/// A chunk record's header, read by hand so that a chunk cut short still shows it.
struct ChunkHeader {
    /// Bytes of the header in the record's body.
    len: usize,
    uncompressed_size: u64,
    crc: u32,
    compression: String,
    compressed_size: u64,
}

impl ChunkHeader {
    /// The header at the start of `body`, if whole and well-formed.
    fn parse(body: &[u8]) -> Option<ChunkHeader> {
        // start time, end time, uncompressed size, CRC, compression name length.
        let fixed = 8 + 8 + 8 + 4 + 4;
        if body.len() < fixed {
            return None;
        }
        let uncompressed_size = u64_at(body, 16);
        let crc = u32::from_le_bytes(body[24..28].try_into().ok()?);
        let name_len = u32::from_le_bytes(body[28..32].try_into().ok()?) as usize;
        let name_end = fixed.checked_add(name_len)?;
        let size_end = name_end.checked_add(8)?;
        if body.len() < size_end {
            return None;
        }
        let compression = std::str::from_utf8(&body[fixed..name_end])
            .ok()?
            .to_string();
        Some(ChunkHeader {
            len: size_end,
            uncompressed_size,
            crc,
            compression,
            compressed_size: u64_at(body, name_end),
        })
    }

    /// Why a record of `length` bytes cannot hold this chunk, if it cannot.
    fn length_mismatch(&self, length: u64) -> Option<String> {
        let expected = (self.len as u64).checked_add(self.compressed_size);
        (expected != Some(length)).then(|| {
            format!(
                "a chunk whose record length ({length} bytes) and data size ({} bytes) disagree",
                self.compressed_size
            )
        })
    }
}

/// Why a record of `length` bytes, of which only `available` are in the file, cannot be a torn
/// tail: its own header says another length.
fn frame_mismatch(opcode: u8, available: &[u8], length: u64) -> Option<String> {
    match opcode {
        op::CHUNK => ChunkHeader::parse(available)?.length_mismatch(length),
        op::MESSAGE_INDEX if available.len() >= 6 => {
            let entries = u32::from_le_bytes(available[2..6].try_into().ok()?) as u64;
            (entries + 6 != length).then(|| {
                format!(
                    "a message index whose record length ({length} bytes) and entries \
                     ({entries} bytes) disagree"
                )
            })
        }
        _ => None,
    }
}

/// The file ends with the end magic: it was finished, so nothing in it is a torn tail.
fn ends_with_magic(bytes: &[u8]) -> bool {
    let magic = mcap::MAGIC.len();
    bytes.len() >= 2 * magic + FOOTER_RECORD && &bytes[bytes.len() - magic..] == mcap::MAGIC
}

/// zstd data decompressed, at most `size` + 1 bytes of it.
fn unzstd(data: &[u8], size: u64) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    let decoder = zstd::stream::read::Decoder::with_buffer(data)
        .map_err(|_| "whose zstd data cannot be read".to_string())?;
    decoder
        .take(size + 1)
        .read_to_end(&mut out)
        .map_err(|_| "whose zstd data do not decompress".to_string())?;
    Ok(out)
}

/// A compression name for a message: as written when it is a short word, else not quoted.
fn compression_name(name: &str) -> String {
    if !name.is_empty() && name.len() <= 16 && name.bytes().all(|b| b.is_ascii_alphanumeric()) {
        format!("'{name}', which hilrig does not read")
    } else {
        "an unknown compression".to_string()
    }
}

fn record_name(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "header record",
        op::FOOTER => "footer",
        op::SCHEMA => "schema record",
        op::CHANNEL => "channel record",
        op::MESSAGE => "message record",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics record",
        op::METADATA => "metadata record",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset record",
        op::DATA_END => "data-end record",
        _ => "record",
    }
}

/// The little-endian u64 at `at` (the caller has checked 8 bytes are there).
fn u64_at(bytes: &[u8], at: usize) -> u64 {
    let mut b = [0u8; 8];
    b.copy_from_slice(&bytes[at..at + 8]);
    u64::from_le_bytes(b)
}
