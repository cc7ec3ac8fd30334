//! Encode and decode errors.

use crate::message::RejectReason;

/// Why a datagram was not decoded. Decoding never panics; every malformed input ends
/// here.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Fewer bytes than the header or the message needs.
    #[error("packet truncated")]
    Truncated,
    /// Bytes left over after the message.
    #[error("trailing bytes after the message")]
    TrailingBytes,
    /// The first 4 bytes are not [`MAGIC`](crate::MAGIC): not a hapticnet packet.
    #[error("bad magic {0:02x?} (not a hapticnet packet)")]
    BadMagic([u8; 4]),
    /// The peer speaks another protocol version.
    #[error("unsupported protocol version {got} (this side speaks {supported})")]
    UnsupportedVersion {
        /// Version in the packet.
        got: u16,
        /// Version this crate speaks ([`PROTOCOL_VERSION`](crate::PROTOCOL_VERSION)).
        supported: u16,
    },
    /// Header byte 6 is not a known [`MessageKind`](crate::MessageKind) code.
    #[error("unknown message kind 0x{0:02x}")]
    UnknownKind(u8),
    /// Header byte 7 is not a known [`Sender`](crate::Sender) code.
    #[error("invalid sender code {0}")]
    InvalidSender(u8),
    /// An enum field (slot, timing mode, profile kind, reason …) holds an unknown code.
    #[error("invalid enum code {tag}")]
    InvalidEnum {
        /// The code found.
        tag: u64,
    },
    /// A string is not valid UTF-8.
    #[error("string is not valid UTF-8")]
    InvalidUtf8,
    /// A float is NaN or infinite.
    #[error("{field} is not finite")]
    NonFinite {
        /// Which field.
        field: &'static str,
    },
    /// A length prefix exceeds the cap; nothing was allocated for it.
    #[error("length {len} exceeds the cap of {max} bytes")]
    Oversize {
        /// The length prefix found.
        len: u64,
        /// The cap ([`MAX_FIELD_BYTES`](crate::MAX_FIELD_BYTES)).
        max: usize,
    },
    /// The axes mask has bits other than x, y, z set.
    #[error("invalid axes mask 0b{0:08b}")]
    InvalidAxes(u8),
    /// A [`Welcome`](crate::Welcome)'s header hash is not the hash of the config it
    /// carries.
    #[error("welcome header config hash {header:#018x} != hash of its config {body:#018x}")]
    ConfigHashMismatch {
        /// Hash in the header.
        header: u64,
        /// Hash of the carried config.
        body: u64,
    },
    /// Any other malformation the codec reports.
    #[error("malformed packet: {0}")]
    Malformed(&'static str),
}

impl DecodeError {
    /// The [`RejectReason`] a server should answer with, or `None` when the datagram
    /// should be dropped silently (it is not a hapticnet packet at all).
    pub const fn reject_reason(&self) -> Option<RejectReason> {
        match self {
            DecodeError::BadMagic(_) => None,
            DecodeError::UnsupportedVersion { .. } => Some(RejectReason::BadVersion),
            DecodeError::ConfigHashMismatch { .. } => Some(RejectReason::ConfigMismatch),
            _ => Some(RejectReason::Malformed),
        }
    }

    /// A fixed name per variant (no payload), for counting rejections: a flood of
    /// distinct bad bytes must not create distinct counters.
    pub const fn name(&self) -> &'static str {
        match self {
            DecodeError::Truncated => "decode: truncated",
            DecodeError::TrailingBytes => "decode: trailing bytes",
            DecodeError::BadMagic(_) => "decode: bad magic",
            DecodeError::UnsupportedVersion { .. } => "decode: unsupported version",
            DecodeError::UnknownKind(_) => "decode: unknown kind",
            DecodeError::InvalidSender(_) => "decode: invalid sender",
            DecodeError::InvalidEnum { .. } => "decode: invalid enum",
            DecodeError::InvalidUtf8 => "decode: invalid utf-8",
            DecodeError::NonFinite { .. } => "decode: non-finite value",
            DecodeError::Oversize { .. } => "decode: oversize field",
            DecodeError::InvalidAxes(_) => "decode: invalid axes",
            DecodeError::ConfigHashMismatch { .. } => "decode: welcome hash mismatch",
            DecodeError::Malformed(_) => "decode: malformed",
        }
    }
}

/// Why a packet was not encoded. Nothing is sent that the other side would refuse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EncodeError {
    /// The output buffer is shorter than the packet.
    #[error("buffer too small: packet needs {needed} bytes, buffer has {available}")]
    BufferTooSmall {
        /// Bytes the packet needs.
        needed: usize,
        /// Bytes the buffer has.
        available: usize,
    },
    /// A string or byte field is longer than [`MAX_FIELD_BYTES`](crate::MAX_FIELD_BYTES).
    #[error("{field} is {len} bytes, more than the cap of {max}")]
    Oversize {
        /// Which field.
        field: &'static str,
        /// Its length in bytes.
        len: usize,
        /// The cap.
        max: usize,
    },
    /// A float is NaN or infinite.
    #[error("{field} is not finite")]
    NonFinite {
        /// Which field.
        field: &'static str,
    },
    /// The axes mask has bits other than x, y, z set.
    #[error("invalid axes mask 0b{0:08b}")]
    InvalidAxes(u8),
    /// A [`Welcome`](crate::Welcome)'s header hash is not `config_hash(&config)`.
    #[error("welcome header config hash {header:#018x} != hash of its config {body:#018x}")]
    ConfigHashMismatch {
        /// Hash in the header.
        header: u64,
        /// Hash of the carried config.
        body: u64,
    },
    /// The underlying codec failed (should not happen for a checked packet).
    #[error("codec error: {0}")]
    Codec(&'static str),
}

/// A field-level problem found by the checks shared by encoder and decoder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Invalid {
    NonFinite(&'static str),
    Oversize {
        field: &'static str,
        len: usize,
        max: usize,
    },
    Axes(u8),
    Jitter(u8),
    Scheme(u8),
    /// A device capability below zero.
    Negative(&'static str),
    ConfigHash {
        header: u64,
        body: u64,
    },
}

impl From<Invalid> for EncodeError {
    fn from(e: Invalid) -> EncodeError {
        match e {
            Invalid::NonFinite(field) => EncodeError::NonFinite { field },
            Invalid::Oversize { field, len, max } => EncodeError::Oversize { field, len, max },
            Invalid::Axes(bits) => EncodeError::InvalidAxes(bits),
            Invalid::Jitter(_) => EncodeError::Codec("unknown jitter kind"),
            Invalid::Scheme(_) => EncodeError::Codec("unknown scheme kind"),
            Invalid::Negative(_) => EncodeError::Codec("negative device capability"),
            Invalid::ConfigHash { header, body } => {
                EncodeError::ConfigHashMismatch { header, body }
            }
        }
    }
}

impl From<Invalid> for DecodeError {
    fn from(e: Invalid) -> DecodeError {
        match e {
            Invalid::NonFinite(field) => DecodeError::NonFinite { field },
            Invalid::Oversize { len, max, .. } => DecodeError::Oversize {
                len: len as u64,
                max,
            },
            Invalid::Axes(bits) => DecodeError::InvalidAxes(bits),
            Invalid::Jitter(_) => DecodeError::Malformed("unknown jitter kind"),
            Invalid::Scheme(_) => DecodeError::Malformed("unknown scheme kind"),
            Invalid::Negative(_) => DecodeError::Malformed("negative device capability"),
            Invalid::ConfigHash { header, body } => {
                DecodeError::ConfigHashMismatch { header, body }
            }
        }
    }
}

/// Maps a wincode read error onto the typed decode error.
pub(crate) fn from_read(e: wincode::ReadError) -> DecodeError {
    use wincode::ReadError as R;
    match e {
        // Reading from a slice fails with `Io` only when the slice runs out.
        R::Io(_) => DecodeError::Truncated,
        R::TrailingBytes => DecodeError::TrailingBytes,
        R::PreallocationSizeLimit { needed, limit } => DecodeError::Oversize {
            len: needed as u64,
            max: limit,
        },
        R::InvalidTagEncoding(tag) => DecodeError::InvalidEnum { tag: tag as u64 },
        R::InvalidUtf8Encoding(_) | R::InvalidUtf8Code(_) | R::InvalidCharLead(_) => {
            DecodeError::InvalidUtf8
        }
        R::LengthEncodingOverflow(_) | R::PointerSizedReadError => {
            DecodeError::Malformed("length prefix does not fit in usize")
        }
        R::InvalidBoolEncoding(_) => DecodeError::Malformed("invalid bool"),
        _ => DecodeError::Malformed("invalid encoding"),
    }
}

/// Maps a wincode write error onto the typed encode error.
pub(crate) fn from_write(e: wincode::WriteError, needed: usize, available: usize) -> EncodeError {
    use wincode::WriteError as W;
    match e {
        W::Io(_) => EncodeError::BufferTooSmall { needed, available },
        W::PreallocationSizeLimit { needed, limit } => EncodeError::Oversize {
            field: "sequence",
            len: needed,
            max: limit,
        },
        _ => EncodeError::Codec("wincode write failed"),
    }
}
