//! A processor-in-the-loop node (`dswmpc-sim pil`): the firmware image
//! `dswmpc-pil` on the emulated Cortex-M4F (QEMU's mps2-an386 under
//! `-icount shift=0`: one instruction a nanosecond of the core's time), one
//! station on a real bus. Its UART0 is a TCP socket to this process, which
//! speaks SLCAN on it as a USB-CAN adapter's host driver does
//! ([`crate::bus::slcan`]) and bridges it to the bus: the frames the node's
//! acceptance filter takes go down the link, the node's frames go out on the
//! bus. The image prints a line per step on its semihosting console (QEMU's
//! stdout): those become the node's [`StepRecord`]s, with the step's
//! instruction count as its time.
//!
//! The image carries its own tables; it names their digest at start, and a
//! digest other than the run's tables' is refused before the node joins.

use super::node::{NodeIo, NodeSummary};
use super::StepRecord;
use crate::bus::slcan::{from_slcan, open_channel, write_frame, LineReader};
use crate::bus::{CanFrame, Received};
use crate::record::{RowQp, RowStatus};
use crate::sim::SimError;
use dswmpc_kernel::controller::Settings;
use dswmpc_kernel::node::NodeStats;
use dswmpc_kernel::tables::PlantTable;
use dswmpc_slcan::Message;
use std::io::{self, BufRead, BufReader};
use std::net::{TcpListener, TcpStream};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The emulated board and its clock (docs/benchmarks.md, "Firmware").
pub const QEMU_MACHINE: [&str; 4] = ["-cpu", "cortex-m4", "-machine", "mps2-an386"];

/// The board the step times are quoted for (the NUCLEO-G474RE's core clock).
pub const BOARD_HZ: u64 = 170_000_000;

/// How a PIL node is started.
#[derive(Debug, Clone)]
pub struct PilJob {
    /// The `dswmpc-pil` ELF, built with the tables of the run's spec.
    pub image: PathBuf,
    /// The `qemu-system-arm` executable.
    pub qemu: PathBuf,
    /// How long QEMU may take to connect and name its node.
    pub start_timeout: Duration,
}

/// Why a PIL node stopped early.
#[derive(Debug, thiserror::Error)]
pub enum PilError {
    #[error(transparent)]
    Setup(#[from] SimError),
    #[error("the bus: {0}")]
    Bus(#[source] io::Error),
    #[error("the serial link to the image: {0}")]
    Link(#[source] io::Error),
    #[error("{qemu}: cannot start the emulator: {source}")]
    Qemu {
        qemu: String,
        #[source]
        source: io::Error,
    },
    #[error("the image: {0}")]
    Image(String),
    #[error("no frame for {0:?}: the plant is gone")]
    Idle(Duration),
}

/// What the image said of its steps (its `pil stats` line).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ImageStats {
    pub steps: u64,
    /// Instructions of the node's poll that stepped: the worst and the mean.
    pub worst: u64,
    pub mean: u64,
    /// Ticks that ended before the node stepped.
    pub missed: u64,
    /// SLCAN lines that were no message, frames while closed, frames SLCAN
    /// cannot carry.
    pub malformed: u64,
    pub closed: u64,
    pub unsendable: u64,
}

/// What a PIL node did: the node's counters as the image gave them, the
/// bridge's transport counters.
#[derive(Debug, Clone, Copy)]
pub struct PilSummary {
    pub node: NodeSummary,
    pub image: ImageStats,
}

/// The emulator, killed if the station stops early.
struct Emulator(Child);

impl Drop for Emulator {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Run node `index` of `tables` as the image of `job`, bridged to `io.bus`,
/// until the image ends on the plant's end-of-run Sync.
pub fn run_pil(
    tables: &PlantTable<'_, f32>,
    index: usize,
    job: &PilJob,
    io: NodeIo<'_>,
) -> Result<PilSummary, PilError> {
    let NodeIo {
        bus,
        timing,
        ready,
        record,
    } = io;
    // the acceptance filter is the kernel node's own
    let filter = super::node::kernel_node::<f32>(tables, index, Settings::default())?;
    bus.set_filter(&|id| filter.accepts(id))
        .map_err(PilError::Bus)?;

    // --- start: the emulator, its console, its serial link -------------------
    let listener = TcpListener::bind("127.0.0.1:0").map_err(PilError::Link)?;
    let port = listener.local_addr().map_err(PilError::Link)?.port();
    let mut qemu = Emulator(spawn_qemu(job, index, timing.deadline, port)?);
    let console = console_lines(&mut qemu.0)?;
    let stream = accept(&listener, &mut qemu.0, job.start_timeout)?;
    check_banner(&console, tables, index, job.start_timeout)?;
    let mut link = stream.try_clone().map_err(PilError::Link)?;
    let mut reader = LineReader::new(stream);
    open_channel(&mut reader, &mut link).map_err(PilError::Link)?;
    let from_image = link_frames(reader);
    ready();

    // --- the bridge, until the image exits -----------------------------------
    let mut said = Said {
        nx: tables.subsystems[index].nx,
        record,
        image: None,
        node: NodeStats::default(),
    };
    let mut send_errors = 0u64;
    let mut last_frame = Instant::now();
    loop {
        let got = bus
            .recv(Duration::from_micros(300))
            .map_err(PilError::Bus)?;
        if let Some(Received::Frame(f)) = got {
            last_frame = Instant::now();
            write_frame(&mut link, &f).map_err(PilError::Link)?;
        }
        while let Ok(f) = from_image.try_recv() {
            // a full queue (a flooded bus) loses this frame, not the node
            if bus.send(&f).is_err() {
                send_errors += 1;
            }
        }
        while let Ok(line) = console.try_recv() {
            said.line(&line)?;
        }
        if let Some(status) = qemu.0.try_wait().map_err(PilError::Link)? {
            // the console's last lines, then the verdict
            for line in console.iter() {
                said.line(&line)?;
            }
            if !status.success() {
                return Err(PilError::Image(format!(
                    "the emulator exited with {status}"
                )));
            }
            break;
        }
        if last_frame.elapsed() > timing.idle_timeout {
            return Err(PilError::Idle(timing.idle_timeout));
        }
    }
    let image = said
        .image
        .ok_or_else(|| PilError::Image("the image ended without its `pil stats` line".into()))?;
    Ok(PilSummary {
        node: NodeSummary {
            steps: image.steps as usize,
            node: said.node,
            transport: bus.stats(),
            send_errors,
            missed_ticks: image.missed,
        },
        image,
    })
}

/// What the image's console said: its steps (recorded as they come) and,
/// at the end, its counters.
struct Said<'r> {
    nx: usize,
    record: &'r mut dyn FnMut(&StepRecord),
    image: Option<ImageStats>,
    node: NodeStats,
}

impl Said<'_> {
    fn line(&mut self, line: &str) -> Result<(), PilError> {
        if let Some(r) = parse_step(line, self.nx) {
            (self.record)(&r?);
        } else if let Some(s) = parse_stats(line) {
            let (image, node) = s?;
            self.image = Some(image);
            self.node = node;
        } else {
            // anything else (a FAIL line) goes to the station's log
            eprintln!("image: {line}");
        }
        Ok(())
    }
}

/// QEMU with the image, its UART0 a TCP client of `port` (`nodelay`: each
/// SLCAN line goes out at once), its console on stdout.
fn spawn_qemu(
    job: &PilJob,
    index: usize,
    deadline: Duration,
    port: u16,
) -> Result<Child, PilError> {
    let args = format!(
        "enable=on,target=native,arg=pil,arg=node={},arg=deadline_us={}",
        index + 1,
        deadline.as_micros().min(u128::from(u32::MAX))
    );
    Command::new(&job.qemu)
        .args(QEMU_MACHINE)
        .args(["-display", "none", "-monitor", "none", "-icount", "shift=0"])
        .args(["-semihosting-config", &args])
        .args([
            "-chardev",
            &format!("socket,id=can0,host=127.0.0.1,port={port},nodelay=on"),
        ])
        .args(["-serial", "chardev:can0", "-kernel"])
        .arg(&job.image)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|source| PilError::Qemu {
            qemu: job.qemu.display().to_string(),
            source,
        })
}

/// The image's console, line by line, on a channel.
fn console_lines(qemu: &mut Child) -> Result<mpsc::Receiver<String>, PilError> {
    let out = qemu
        .stdout
        .take()
        .ok_or_else(|| PilError::Image("no console".into()))?;
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    Ok(rx)
}

/// The emulator's connection to the listener, within `timeout`.
fn accept(
    listener: &TcpListener,
    qemu: &mut Child,
    timeout: Duration,
) -> Result<TcpStream, PilError> {
    listener.set_nonblocking(true).map_err(PilError::Link)?;
    let until = Instant::now() + timeout;
    loop {
        match listener.accept() {
            Ok((s, _)) => {
                s.set_nonblocking(false).map_err(PilError::Link)?;
                s.set_nodelay(true).map_err(PilError::Link)?;
                return Ok(s);
            }
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
            Err(e) => return Err(PilError::Link(e)),
        }
        if let Some(status) = qemu.try_wait().map_err(PilError::Link)? {
            return Err(PilError::Image(format!(
                "the emulator exited ({status}) before it connected its UART"
            )));
        }
        if Instant::now() > until {
            return Err(PilError::Image(format!(
                "the emulator did not connect its UART within {timeout:?}"
            )));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The image's first line names its node, deadline and tables' digest: it
/// must be the node asked for, with the run's tables.
fn check_banner(
    console: &mpsc::Receiver<String>,
    tables: &PlantTable<'_, f32>,
    index: usize,
    timeout: Duration,
) -> Result<(), PilError> {
    let until = Instant::now() + timeout;
    loop {
        let left = until.saturating_duration_since(Instant::now());
        let line = console
            .recv_timeout(left)
            .map_err(|_| PilError::Image(format!("no `pil node=` line within {timeout:?}")))?;
        let Some(rest) = line.strip_prefix("pil node=") else {
            if line.starts_with("FAIL") {
                return Err(PilError::Image(line));
            }
            continue;
        };
        let node = rest.split(' ').next().unwrap_or("");
        if node != (index + 1).to_string() {
            return Err(PilError::Image(format!(
                "the image runs node {node}, not {}",
                index + 1
            )));
        }
        // the image prints the three digest bytes as one word
        let [a, b, c] = tables.digest.0;
        let want = u32::from_be_bytes([0, a, b, c]);
        let got = word(rest, "digest");
        return match got.and_then(|h| u32::from_str_radix(h, 16).ok()) {
            Some(g) if g == want => Ok(()),
            _ => Err(PilError::Image(format!(
                "the image's tables have digest {} but the run's tables {want:06X}: build the image from the run's spec (DSWMPC_TABLES_RS)",
                got.unwrap_or("(none)"),
            ))),
        };
    }
}

/// The frames the image sends, on a channel (SLCAN lines that are no frame
/// are the image's answers to commands: dropped).
fn link_frames(mut reader: LineReader<TcpStream>) -> mpsc::Receiver<CanFrame> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        while let Ok(Some(line)) = reader.next_line() {
            if let Ok(Message::Frame(f)) = line {
                if let Some(f) = from_slcan(&f) {
                    if tx.send(f).is_err() {
                        break;
                    }
                }
            }
        }
    });
    rx
}

/// `key=value` in a console line's words.
fn word<'l>(line: &'l str, key: &str) -> Option<&'l str> {
    line.split(' ')
        .find_map(|w| w.strip_prefix(key)?.strip_prefix('='))
}

fn number(line: &str, key: &str) -> Result<u64, PilError> {
    word(line, key)
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| PilError::Image(format!("no {key}= in `{line}`")))
}

/// A `step` line as the node's record: the nominal state from its f32 bits,
/// the step's instructions as its time (nanoseconds of the emulated core).
fn parse_step(line: &str, nx: usize) -> Option<Result<StepRecord, PilError>> {
    let rest = line.strip_prefix("step ")?;
    let bad = || PilError::Image(format!("a step line unread: `{line}`"));
    let name = |key: &str| -> Result<serde_json::Value, PilError> {
        Ok(serde_json::Value::String(
            word(rest, key).ok_or_else(bad)?.to_string(),
        ))
    };
    let record = || -> Result<StepRecord, PilError> {
        let status: RowStatus = serde_json::from_value(name("status")?).map_err(|_| bad())?;
        let qp: RowQp = serde_json::from_value(name("qp")?).map_err(|_| bad())?;
        let x_nominal = word(rest, "xn")
            .ok_or_else(bad)?
            .split(',')
            .map(|h| u32::from_str_radix(h, 16).map(|b| f64::from(f32::from_bits(b))))
            .collect::<Result<Vec<f64>, _>>()
            .map_err(|_| bad())?;
        if x_nominal.len() != nx {
            return Err(bad());
        }
        Ok(StepRecord {
            t: number(rest, "t")? as usize,
            status,
            qp_status: RowQp::of_step(status, qp),
            iterations: u16::try_from(number(rest, "iterations")?).map_err(|_| bad())?,
            solve_ns: number(rest, "instructions")?,
            x_nominal,
            forced: number(rest, "forced")? != 0,
        })
    };
    Some(record())
}

/// The image's `pil stats` line: its own counters and the node's.
fn parse_stats(line: &str) -> Option<Result<(ImageStats, NodeStats), PilError>> {
    let rest = line.strip_prefix("pil stats ")?;
    let read = || -> Result<(ImageStats, NodeStats), PilError> {
        let n = |key: &str| number(rest, key).map(|v| u32::try_from(v).unwrap_or(u32::MAX));
        let image = ImageStats {
            steps: number(rest, "steps")?,
            worst: number(rest, "worst")?,
            mean: number(rest, "mean")?,
            missed: number(rest, "missed")?,
            malformed: number(rest, "malformed")?,
            closed: number(rest, "closed")?,
            unsendable: number(rest, "unsendable")?,
        };
        let node = NodeStats {
            rejected: n("rejected")?,
            stale: n("stale")?,
            forced: n("forced")?,
            replans: n("replans")?,
            replans_late: n("replans_late")?,
            restarts: n("restarts")?,
            ..NodeStats::default()
        };
        Ok((image, node))
    };
    Some(read())
}

/// A step's instructions as a share of `period` at the board's clock.
pub fn share_of_period(instructions: u64, period: Duration) -> f64 {
    let ns = period.as_nanos() as f64;
    if ns == 0.0 {
        return 0.0;
    }
    instructions as f64 * 1e9 / BOARD_HZ as f64 / ns
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_line_reads_as_its_record() {
        let line = "step t=3 status=FallbackQp qp=IterationCap iterations=40 instructions=12345 forced=1 xn=3F800000,C0000000";
        let r = parse_step(line, 2).unwrap().unwrap();
        assert_eq!(r.t, 3);
        assert_eq!(r.status, RowStatus::FallbackQp);
        assert_eq!(r.qp_status, RowQp::IterationCap);
        assert_eq!((r.iterations, r.solve_ns, r.forced), (40, 12345, true));
        assert_eq!(r.x_nominal, vec![1.0, -2.0]);
    }

    #[test]
    fn a_bad_step_line_is_an_error_not_a_record() {
        for line in [
            "step t=3 status=Fine qp=Optimal iterations=4 instructions=1 forced=0 xn=0",
            "step t=3 status=Optimal qp=Optimal iterations=4 instructions=1 forced=0 xn=0,0,0",
            "step t=x status=Optimal qp=Optimal iterations=4 instructions=1 forced=0 xn=0",
            "step t=3 status=Optimal qp=Optimal iterations=70000 instructions=1 forced=0 xn=0",
        ] {
            assert!(matches!(parse_step(line, 1), Some(Err(_))), "{line}");
        }
        assert!(parse_step("pil node=1", 1).is_none());
    }

    #[test]
    fn the_stats_line_gives_the_image_and_node_counters() {
        let line = "pil stats steps=15 worst=28880 mean=9000 missed=1 sent=40 received=90 malformed=0 closed=2 unsendable=0 rejected=1 stale=3 forced=0 replans=2 replans_late=0 restarts=0";
        let (s, n) = parse_stats(line).unwrap().unwrap();
        assert_eq!((s.steps, s.worst, s.mean, s.closed), (15, 28880, 9000, 2));
        assert_eq!(s.missed, 1);
        assert_eq!((n.rejected, n.stale, n.replans), (1, 3, 2));
    }

    #[test]
    fn a_share_of_the_period_is_at_the_board_clock() {
        // 17,000 instructions at 170 MHz are 100 us: 1 % of 10 ms
        let s = share_of_period(17_000, Duration::from_millis(10));
        assert!((s - 0.01).abs() < 1e-12);
    }
}
