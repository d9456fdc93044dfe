//! `dswmpc-sim dbc SPEC --out FILE.dbc`: the DBC file of a spec's bus, so that
//! cantools, SavvyCAN and Wireshark decode every frame a run puts on it.
//!
//! Every message's length, every signal's start bit and length and the CRC's
//! place come from the kernel's codec (`FrameKind::layout`,
//! `FrameKind::wire_fields`): nothing here repeats a layout. What this file
//! adds is the DBC syntax and the comments. `docs/dswmpc.dbc` is this output
//! for `examples/paper/example1.toml` (a test keeps it so).
//!
//! The form: every signal little-endian (`@1`, Intel byte order), integers
//! unsigned with their full range, floats as signed 32-bit signals marked IEEE
//! float by `SIG_VALTYPE_ ... : 1`, the CRC as the last signal (DBC tools do
//! not compute it), padding as unsigned gaps; `VFrameFormat` 14
//! (`StandardCAN_FD`) and `CANFD_BRS` 1 on the frames over 8 bytes,
//! `VFrameFormat` 0 (`StandardCAN`) and `CANFD_BRS` 0 on the classic ones.

use super::BusPlant;
use crate::app::AppError;
use dswmpc_kernel::frames::{CrcKind, Dims, FieldType, FrameKind, Layout, WireField};
use std::fmt::Write;
use std::path::Path;

/// The range of a finite f32, as the DBC gives it.
const F32_RANGE: &str = "[-3.4028235E+38|3.4028235E+38]";

/// Generate the DBC of the spec in `spec` and write it to `out` atomically; a
/// one-line report.
pub fn dbc_command(spec: &Path, out: &Path) -> Result<String, AppError> {
    let plant = BusPlant::read(spec)?;
    let text = dbc(&plant);
    crate::paper::write_atomic(out, &text)?;
    Ok(format!(
        "{}: {} messages for {} nodes of {} ({} bytes)",
        out.display(),
        2 + 5 * plant.dims.len(),
        plant.dims.len(),
        spec.display(),
        text.len()
    ))
}

/// One message of the DBC.
struct Message {
    id: u16,
    name: String,
    kind: FrameKind,
    node: usize,
    layout: Layout,
    dims: Dims,
    sender: String,
    receivers: String,
}

fn node_name(i: usize) -> String {
    format!("NODE{i}")
}

/// The receivers' list, `Vector__XXX` (the DBC's "nobody") if empty.
fn list(names: Vec<String>) -> String {
    if names.is_empty() {
        "Vector__XXX".to_string()
    } else {
        names.join(",")
    }
}

/// Every message of the bus in id order (Sync, then per kind every node).
fn messages(plant: &BusPlant) -> Vec<Message> {
    let m = plant.dims.len();
    let all_nodes = || (0..m).map(node_name).collect::<Vec<_>>();
    let others = |i: usize| (0..m).filter(move |&j| j != i).map(node_name);
    let mut out = Vec::new();
    for kind in FrameKind::ALL {
        let nodes: Vec<usize> = if matches!(kind, FrameKind::Sync | FrameKind::Recovery) {
            vec![0]
        } else {
            (0..m).collect()
        };
        for i in nodes {
            let dims = plant.dims[i];
            // from_spec checked that every layout fits
            let Ok(layout) = kind.layout(dims) else {
                continue;
            };
            let Ok(id) = kind.id(i as u8) else { continue };
            let (name, sender, receivers) = match kind {
                FrameKind::Sync => ("SYNC".to_string(), "PLANT".to_string(), all_nodes()),
                FrameKind::Recovery => ("RECOVERY".to_string(), "PLANT".to_string(), all_nodes()),
                FrameKind::Actuation => (
                    format!("ACTUATION_{i}"),
                    node_name(i),
                    vec!["PLANT".to_string()],
                ),
                FrameKind::Measurement => (
                    format!("MEASUREMENT_{i}"),
                    "PLANT".into(),
                    vec![node_name(i)],
                ),
                FrameKind::Reference => (
                    format!("{}_{i}", kind_upper(kind)),
                    node_name(i),
                    plant.subscribers[i].iter().map(|&j| node_name(j)).collect(),
                ),
                FrameKind::Replan => (
                    format!("{}_{i}", kind_upper(kind)),
                    node_name(i),
                    plant.replan_listeners[i]
                        .iter()
                        .map(|&j| node_name(j))
                        .collect(),
                ),
                FrameKind::Heartbeat => (
                    format!("HEARTBEAT_{i}"),
                    node_name(i),
                    std::iter::once("PLANT".to_string())
                        .chain(others(i))
                        .collect(),
                ),
            };
            out.push(Message {
                id,
                name,
                kind,
                node: i,
                layout,
                dims,
                sender,
                receivers: list(receivers),
            });
        }
    }
    out
}

fn kind_upper(kind: FrameKind) -> &'static str {
    match kind {
        FrameKind::Sync => "SYNC",
        FrameKind::Recovery => "RECOVERY",
        FrameKind::Actuation => "ACTUATION",
        FrameKind::Measurement => "MEASUREMENT",
        FrameKind::Reference => "REFERENCE",
        FrameKind::Replan => "REPLAN",
        FrameKind::Heartbeat => "HEARTBEAT",
    }
}

/// The DBC name of a field element: `x_ref`, element 1 -> `XRef1`.
fn signal_name(f: &WireField) -> String {
    let mut s: String = f
        .name
        .split('_')
        .map(|w| {
            let mut c = w.chars();
            c.next()
                .map(|h| h.to_ascii_uppercase().to_string() + c.as_str())
                .unwrap_or_default()
        })
        .collect();
    if let Some(k) = f.element {
        let _ = write!(s, "{k}");
    }
    s
}

/// One `SG_` line: start bit, length, little-endian, sign, factor/offset, range.
fn signal_line(name: &str, start: usize, ty: Option<FieldType>, bits: usize, rx: &str) -> String {
    let (sign, range) = match ty {
        Some(FieldType::F32) => ('-', F32_RANGE.to_string()),
        _ => ('+', format!("[0|{}]", (1u64 << bits) - 1)),
    };
    format!(" SG_ {name} : {start}|{bits}@1{sign} (1,0) {range} \"\" {rx}\n")
}

fn crc_name(c: CrcKind) -> &'static str {
    match c {
        CrcKind::Crc8Autosar => "CRC-8/AUTOSAR",
        CrcKind::Crc16Ibm3740 => "CRC-16/IBM-3740",
    }
}

/// The comment of a message.
fn message_comment(m: &Message) -> String {
    let i = m.node;
    match m.kind {
        FrameKind::Sync => "Sync: plant/host to all, starts a tick.".into(),
        FrameKind::Recovery => "Recovery: plant to all, after a Sync with flag 0x04: which nodes' Actuation of the tick before was replaced by the packet's input, whose Reference of that tick is sent again, and whose Replan frames of it.".into(),
        FrameKind::Actuation => format!("Actuation: node {i} to plant, u_{i}(t)."),
        FrameKind::Measurement => format!("Measurement: plant to node {i}, x_{i}(t)."),
        FrameKind::Reference => format!(
            "Reference: node {i} to its neighbours (at start-up also the coordinator, PLANT, sends node {i}'s plan on this id)."
        ),
        FrameKind::Replan => format!(
            "Replan: node {i} to the nodes within N hops, its y(0) of the re-plan at a topology switch."
        ),
        FrameKind::Heartbeat => format!("Heartbeat of node {i}."),
    }
}

/// The comment of a field element of node `i`'s frame (docs/frames.md).
fn field_comment(kind: FrameKind, i: usize, f: &WireField) -> String {
    let k = f.element.unwrap_or(0);
    match (kind, f.name) {
        (FrameKind::Sync, "tick") => "Tick (sampling instant t) that starts now; wraps at 2^16.".into(),
        (FrameKind::Sync, "topology") => "Index of the topology in force at this tick.".into(),
        (FrameKind::Sync, "flags") => "Loop flags (bit field): bit 0 (0x01) = start-up plan follows (the coordinator sends every node's first references on its Reference id); bit 1 (0x02) = the run ends; bit 2 (0x04) = a Recovery frame follows; bit 3 (0x08) = the start windows of the nodes it names replaced are sent again; other bits reserved, 0.".into(),
        (FrameKind::Recovery, "tick") => "The tick that starts now (the Sync's); the masks are about the tick before.".into(),
        (FrameKind::Recovery, "topology") => "The topology in force at the tick before.".into(),
        (FrameKind::Recovery, "replaced") => format!("Nodes whose Actuation of the tick before was replaced by the shifted plan's input (packet), byte {k}: bit b is node 8 * {k} + b."),
        (FrameKind::Recovery, "replan") => format!("Nodes whose Replan frames of the tick before (a switch) the plant did not all see; each sends them again, byte {k}: bit b is node 8 * {k} + b."),
        (FrameKind::Recovery, "resend") => format!("Nodes whose Reference of the tick before is sent again (neighbours wait for it), byte {k}: bit b is node 8 * {k} + b."),
        (_, "counter") => "Frame counter of the stream, wraps at 256.".into(),
        (FrameKind::Actuation, "tick") => "Echo of the tick of the measurement answered.".into(),
        (FrameKind::Actuation, "status") => "Controller step status.".into(),
        (FrameKind::Actuation, "iterations") => "QP solver iterations (saturating).".into(),
        (FrameKind::Actuation, "u") => format!("u_{i}(t), input {k} (IEEE 754 float)."),
        (FrameKind::Actuation, "offset") => format!("Packet for the next tick, v_{i}(t) = u^_{i}(1|t) - K_{i} x^_{i}(1|t), input {k}: the plant applies v + K x(t+1) if the next Actuation does not come."),
        (FrameKind::Measurement, "tick") => "Tick the state was measured at.".into(),
        (FrameKind::Measurement, "x") => format!("x_{i}(t), state {k} (IEEE 754 float)."),
        (FrameKind::Reference, "tick") => "Tick t of the plan the samples come from.".into(),
        (FrameKind::Reference, "x_ref") => format!("Reference state sample x~_{i}(t+N), state {k}."),
        (FrameKind::Reference, "u_ref") => format!("Reference input sample u~_{i}(t+N), input {k}."),
        (FrameKind::Replan, "tick") => "The switch tick tau.".into(),
        (FrameKind::Replan, "round") => "Always 0: the sample is y(0), for tau.".into(),
        (FrameKind::Replan, "x") if k == 0 => format!("y_{i}(0) = x^_{i}(1|tau-1), where the coupled terminal-law trajectory of the new topology starts, state 0."),
        (FrameKind::Replan, "x") => format!("y_{i}(0), state {k}."),
        (FrameKind::Replan, "u") => format!("K_{i} y_{i}(0), input {k}."),
        (FrameKind::Heartbeat, "tick") => "Sender's latest tick.".into(),
        (FrameKind::Heartbeat, "digest") => format!("Tables identity, byte {k}: the first 3 bytes of the SHA-256 of the design's tables file body; the plant refuses a node whose digest is not its own."),
        (FrameKind::Heartbeat, "state") => "Bits 0..3: the step status (as in Actuation); bit 4 (0x10) re-plan incomplete at the deadline; bit 5 (0x20) switch inside the dwell time; bit 6 (0x40) re-plan from the measured state (no plan); bit 7 (0x80) a fault the single-fault rules do not cover (Recovery missing, replaced plan not taken, a missed switch).".into(),
        // a field added to the kernel's table and not yet described here
        (_, name) => format!("Field `{name}` (docs/frames.md)."),
    }
}

/// The comment of the CRC signal: what it covers, in inclusive byte ranges.
fn crc_comment(l: &Layout) -> String {
    let crc_at = l.len - l.crc.size();
    let mut s = format!(
        "{} over the id (2 bytes LE) and bytes 0 to {}",
        crc_name(l.crc),
        crc_at - 1
    );
    match l.padding() {
        0 => {}
        1 => {
            let _ = write!(s, " (byte {} is zero padding)", l.body);
        }
        _ => {
            let _ = write!(s, " (bytes {} to {} are zero padding)", l.body, crc_at - 1);
        }
    }
    s.push('.');
    s
}

/// The DBC text of `plant`'s bus (deterministic: the same plant, the same bytes).
pub fn dbc(plant: &BusPlant) -> String {
    let msgs = messages(plant);
    let mut s = String::new();
    s.push_str("VERSION \"dswmpc-frames-1\"\n\n");
    s.push_str(NS);
    s.push_str("\nBS_:\n\n");
    let nodes: Vec<String> = (0..plant.dims.len()).map(node_name).collect();
    let _ = writeln!(s, "BU_: PLANT {}\n", nodes.join(" "));
    for m in &msgs {
        let _ = writeln!(s, "BO_ {} {}: {} {}", m.id, m.name, m.layout.len, m.sender);
        for f in m.kind.wire_fields(m.dims) {
            let bits = 8 * f.ty.size();
            s.push_str(&signal_line(
                &signal_name(&f),
                8 * f.offset,
                Some(f.ty),
                bits,
                &m.receivers,
            ));
        }
        let crc_at = m.layout.len - m.layout.crc.size();
        s.push_str(&signal_line(
            "Crc",
            8 * crc_at,
            None,
            8 * m.layout.crc.size(),
            &m.receivers,
        ));
        s.push('\n');
    }
    s.push('\n');
    let dims: Vec<String> = plant
        .dims
        .iter()
        .map(|d| format!("{}/{}", d.nx, d.nu))
        .collect();
    let _ = writeln!(
        s,
        "CM_ \"dswmpc bus frames of {} ({} subsystems, NX/NU of nodes 0..: {}; N = {}), generated by dswmpc-sim dbc from the kernel's frame codec; layouts in docs/frames.md. Little-endian; classic CAN frames carry CRC-8/AUTOSAR, CAN FD frames CRC-16/IBM-3740, both over the 11-bit id as 2 bytes LE followed by every payload byte before the CRC.\";",
        plant.name,
        plant.dims.len(),
        dims.join(" "),
        plant.horizon
    );
    s.push_str("CM_ BU_ PLANT \"The plant or host simulator, time master.\";\n");
    for (i, d) in plant.dims.iter().enumerate() {
        let _ = writeln!(
            s,
            "CM_ BU_ NODE{i} \"Controller of subsystem {i} (0-based), NX = {}, NU = {}.\";",
            d.nx, d.nu
        );
    }
    for m in &msgs {
        let _ = writeln!(s, "CM_ BO_ {} \"{}\";", m.id, message_comment(m));
        for f in m.kind.wire_fields(m.dims) {
            let c = field_comment(m.kind, m.node, &f);
            let _ = writeln!(s, "CM_ SG_ {} {} \"{c}\";", m.id, signal_name(&f));
        }
        let _ = writeln!(s, "CM_ SG_ {} Crc \"{}\";", m.id, crc_comment(&m.layout));
    }
    s.push_str(ATTRIBUTE_DEFS);
    for m in &msgs {
        let format = if m.layout.is_classic() { 0 } else { 14 };
        let _ = writeln!(s, "BA_ \"VFrameFormat\" BO_ {} {format};", m.id);
    }
    for m in &msgs {
        let brs = u8::from(!m.layout.is_classic());
        let _ = writeln!(s, "BA_ \"CANFD_BRS\" BO_ {} {brs};", m.id);
    }
    for m in &msgs {
        for f in m.kind.wire_fields(m.dims) {
            if f.ty == FieldType::F32 {
                let _ = writeln!(s, "SIG_VALTYPE_ {} {} : 1;", m.id, signal_name(&f));
            }
        }
    }
    s
}

/// The `NS_` block (the new-symbols list DBC editors write).
const NS: &str = "NS_ :
\tNS_DESC_
\tCM_
\tBA_DEF_
\tBA_
\tVAL_
\tCAT_DEF_
\tCAT_
\tFILTER
\tBA_DEF_DEF_
\tEV_DATA_
\tENVVAR_DATA_
\tSGTYPE_
\tSGTYPE_VAL_
\tBA_DEF_SGTYPE_
\tBA_SGTYPE_
\tSIG_TYPE_REF_
\tVAL_TABLE_
\tSIG_GROUP_
\tSIG_VALTYPE_
\tSIGTYPE_VALTYPE_
\tBO_TX_BU_
\tBA_DEF_REL_
\tBA_REL_
\tBA_DEF_DEF_REL_
\tBU_SG_REL_
\tBU_EV_REL_
\tBU_BO_REL_
\tSG_MUL_VAL_
";

/// The attribute definitions: the bus type and, per message, the frame format
/// (Vector's `VFrameFormat` enum: 0 `StandardCAN`, 14 `StandardCAN_FD`) and
/// the bit rate switch.
const ATTRIBUTE_DEFS: &str = r#"BA_DEF_ "BusType" STRING ;
BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","StandardCAN_FD","ExtendedCAN_FD";
BA_DEF_ BO_ "CANFD_BRS" ENUM "0","1";
BA_DEF_DEF_ "BusType" "CAN FD";
BA_DEF_DEF_ "VFrameFormat" "StandardCAN";
BA_DEF_DEF_ "CANFD_BRS" "1";
BA_ "BusType" "CAN FD";
"#;
