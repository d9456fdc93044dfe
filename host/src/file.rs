//! The tables file: a plant's lowered tables ([`PlantData`]) on disk, for the
//! processes of a bus run (`dswmpc-sim node --tables FILE`), so a node loads in
//! milliseconds what the design computed once.
//!
//! Layout: the 16-byte magic `DSWMPC-TABLES\0v2`, the 32-byte SHA-256 of the
//! body, then the body: the postcard encoding of [`PlantData`] (every f64 as
//! its 8 bytes: the node lays out bit for bit the tables an in-process run
//! lays out from the same design). A file whose body does not hash to its
//! digest (a flipped bit, a truncation) is refused. The digest's first three
//! bytes are the tables' identity on the bus ([`short_digest`]).

use crate::data::PlantData;
use dswmpc_kernel::tables::TablesDigest;
use sha2::{Digest, Sha256};
use std::path::Path;
use std::sync::Arc;

/// The file's first bytes (the last two are the format's version).
pub const MAGIC: &[u8; 16] = b"DSWMPC-TABLES\0v2";

/// The magic of the format before the digest, refused with its own message.
const MAGIC_V1: &[u8; 16] = b"DSWMPC-TABLES\0v1";

/// The body of the tables file of `data`: its postcard encoding.
fn body(data: &PlantData) -> Vec<u8> {
    // PlantData holds only plain fields: postcard encodes it
    postcard::to_allocvec(data).unwrap_or_default()
}

/// The SHA-256 of the tables file's body of `data`: the identity of a
/// design's tables (design.json `tables_digest`).
pub fn digest(data: &PlantData) -> [u8; 32] {
    Sha256::digest(body(data)).into()
}

/// The first three bytes of [`digest`]: what a Heartbeat announces and the
/// generated tables carry.
pub fn short_digest(data: &PlantData) -> TablesDigest {
    let d = digest(data);
    TablesDigest([d[0], d[1], d[2]])
}

/// Lower-case hex of bytes.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The bytes of the tables file of `data`.
pub fn to_bytes(data: &PlantData) -> Vec<u8> {
    let body = body(data);
    let mut out = MAGIC.to_vec();
    out.extend_from_slice(&Sha256::digest(&body));
    out.extend(body);
    out
}

/// The tables of a tables file's bytes, or what is wrong with them.
pub fn from_bytes(bytes: &[u8]) -> Result<PlantData, String> {
    if bytes.starts_with(MAGIC_V1) {
        return Err(
            "a tables file of format v1, which has no digest: write it again with `dswmpc-sim lower`"
                .into(),
        );
    }
    let rest = bytes
        .strip_prefix(MAGIC.as_slice())
        .ok_or("not a dswmpc tables file (bad magic)")?;
    if rest.len() < 32 {
        return Err(format!(
            "truncated: {} bytes, shorter than the magic and the digest",
            bytes.len()
        ));
    }
    let (want, body) = rest.split_at(32);
    let got = Sha256::digest(body);
    if got.as_slice() != want {
        return Err(format!(
            "corrupt or truncated: the body ({} bytes) hashes to {}, the file's digest is {}",
            body.len(),
            hex(&got),
            hex(want)
        ));
    }
    let (data, rest): (PlantData, &[u8]) =
        postcard::take_from_bytes(body).map_err(|e| format!("corrupt tables: {e}"))?;
    if !rest.is_empty() {
        return Err(format!("{} bytes after the tables", rest.len()));
    }
    Ok(data)
}

/// A tables file that could not be written: the path and the system's error.
#[derive(Debug, Clone)]
pub struct WriteError {
    pub path: std::path::PathBuf,
    pub source: Arc<std::io::Error>,
}

impl std::fmt::Display for WriteError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "cannot write the outputs: {}: {}",
            self.path.display(),
            self.source
        )
    }
}

impl std::error::Error for WriteError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(self.source.as_ref())
    }
}

/// Write `data` to `path` atomically (a temporary file beside it, renamed).
pub fn write(path: &Path, data: &PlantData) -> Result<(), WriteError> {
    let io = |source: std::io::Error| WriteError {
        path: path.to_path_buf(),
        source: Arc::new(source),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "tables".into());
    let tmp = path.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    std::fs::write(&tmp, to_bytes(data)).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(e)
    })
}

/// Read the tables file at `path`; the error names the file.
pub fn read(path: &Path) -> Result<PlantData, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))
}
