//! [`DurableFile`]: a buffered output file whose `flush` also reaches the
//! disk now and then, so a power loss keeps what was flushed before the
//! last sync.

use std::fs::File;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::Path;
use std::time::{Duration, Instant};

/// Longest time flushed data may sit in the OS cache before a sync.
pub const SYNC_INTERVAL: Duration = Duration::from_secs(1);

/// A buffered file that syncs to disk on `flush` at most every
/// [`SYNC_INTERVAL`] (and always on [`DurableFile::sync`]).
pub struct DurableFile {
    out: BufWriter<File>,
    last_sync: Instant,
}

impl DurableFile {
    /// Creates (or truncates) `path`.
    pub fn create(path: &Path) -> io::Result<Self> {
        Ok(Self {
            out: BufWriter::new(File::create(path)?),
            last_sync: Instant::now(),
        })
    }

    /// Flushes and syncs data and metadata to disk.
    pub fn sync(&mut self) -> io::Result<()> {
        self.out.flush()?;
        self.out.get_ref().sync_all()?;
        self.last_sync = Instant::now();
        Ok(())
    }
}

impl Write for DurableFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.out.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.out.flush()?;
        if self.last_sync.elapsed() >= SYNC_INTERVAL {
            self.out.get_ref().sync_data()?;
            self.last_sync = Instant::now();
        }
        Ok(())
    }
}

impl Seek for DurableFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.out.seek(pos)
    }
}
