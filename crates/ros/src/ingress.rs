//! An in-kernel filter on every UDP socket of a node (docs/design.md §G8, docs/rustdds-datafrag.md).
//!
//! rustdds 0.15.1 allocates and zero-fills a reassembly buffer of the size a DATA_FRAG submessage
//! *claims* for its sample, for a fragment from any writer, matched or not, and keeps it ≥ 10 s:
//! one forged 1 kB datagram costs ~1 GB. rustdds binds its unicast sockets to the wildcard address
//! whatever the discovery range. We cannot change either without patching it, so each node attaches
//! a classic BPF program (`SO_ATTACH_FILTER`, no privileges needed) to the UDP sockets of its
//! process right after the participant has made them. The kernel then drops, before rustdds sees
//! them:
//! - under a localhost-only discovery range, every datagram whose IPv4 source is not in 127.0.0.0/8;
//! - every datagram that is not RTPS (no `RTPS` magic);
//! - every RTPS message with a DATA_FRAG whose sample size exceeds `graph.max_sample_bytes`;
//! - every RTPS message whose DATA_FRAGs claim more than [`MAX_CLAIMS`] samples, counting a
//!   DATA_FRAG of another writer or sequence number than the DATA_FRAG before it, and every
//!   INFO_SRC (which changes the writers' GUID prefix for what follows), so that one datagram
//!   costs rustdds at most `MAX_CLAIMS × graph.max_sample_bytes`; a DATA_FRAG from writer
//!   ENTITYID_UNKNOWN or with a sequence number of 2³² or more (its high word not 0) is dropped;
//! - every RTPS message with more submessages than [`MAX_SUBMESSAGES`] (the program cannot loop,
//!   so it walks the chain unrolled and fails closed beyond it).
//!
//! The program is built here, independently of the kernel, as plain instructions; the tests run it
//! on real sockets.

use anyhow::{Context as _, Result};
use socket2::{Domain, SockFilter, SockRef, Type};
use std::os::unix::fs::FileTypeExt;

/// Submessages the filter walks before it gives up and drops the message. Legitimate RTPS
/// datagrams of our graph carry a handful (INFO_DST, INFO_TS, DATA or DATA_FRAG, HEARTBEAT);
/// rustdds aggregates several samples into one datagram only up to the 1,452-byte fallback
/// budget, i.e. at most ~45 of the smallest submessages.
pub const MAX_SUBMESSAGES: usize = 54;

/// Samples the DATA_FRAGs of one RTPS message may claim. rustdds sends one DATA_FRAG per
/// datagram (carrying as many fragments as fit); other implementations pack several fragments of
/// one sample into a message as consecutive DATA_FRAGs of the same writer and sequence number,
/// which count once; two allow the end of one sample and the start of the next in one message.
pub const MAX_CLAIMS: u32 = 2;

/// What the filter lets through.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IngressPolicy {
    /// Drop datagrams whose IPv4 source is outside 127.0.0.0/8.
    pub loopback_only: bool,
    /// Largest sample size a DATA_FRAG may claim, bytes.
    pub max_sample_bytes: u32,
}

// Classic BPF opcodes (linux/filter.h, linux/bpf_common.h).
const LD: u16 = 0x00;
const LDX: u16 = 0x01;
const ST: u16 = 0x02;
const STX: u16 = 0x03;
const ALU: u16 = 0x04;
const JMP: u16 = 0x05;
const RET: u16 = 0x06;
const MISC: u16 = 0x07;
const W: u16 = 0x00;
const H: u16 = 0x08;
const B: u16 = 0x10;
const IMM: u16 = 0x00;
const ABS: u16 = 0x20;
const IND: u16 = 0x40;
const MEM: u16 = 0x60;
const LEN: u16 = 0x80;
const ADD: u16 = 0x00;
const OR: u16 = 0x40;
const AND: u16 = 0x50;
const LSH: u16 = 0x60;
const JA: u16 = 0x00;
const JEQ: u16 = 0x10;
const JGT: u16 = 0x20;
const JGE: u16 = 0x30;
const K: u16 = 0x00;
const X: u16 = 0x08;
const TAX: u16 = 0x00;
const TXA: u16 = 0x80;
/// Offset of the network header for loads (`SKF_NET_OFF`).
const NET_OFF: i32 = -0x10_0000;
/// The UDP header precedes the payload in a UDP socket's filter.
const UDP_HEADER: u32 = 8;
/// RTPS header: magic, version, vendor, GUID prefix.
const RTPS_HEADER: u32 = 20;
const RTPS_MAGIC: u32 = u32::from_be_bytes(*b"RTPS");
const DATA_FRAG: u32 = 0x16;
const PAD: u32 = 0x01;
const INFO_TS: u32 = 0x09;
const INFO_SRC: u32 = 0x0c;
/// Offsets from the start of a DATA_FRAG submessage of its writerId and of the high and low
/// words of its writerSN.
const WRITER_ID_AT: u32 = 12;
const WRITER_SN_HIGH_AT: u32 = 16;
const WRITER_SN_LOW_AT: u32 = 20;
/// Offset of `sampleSize` from the start of a DATA_FRAG submessage: header 4, extraFlags 2,
/// octetsToInlineQos 2, readerId 4, writerId 4, writerSN 8, fragmentStartingNum 4,
/// fragmentsInSubmessage 2, fragmentSize 2.
const SAMPLE_SIZE_AT: u32 = 32;
/// Scratch cells.
const M_CURSOR: u32 = 1;
const M_TMP: u32 = 2;
const M_ID: u32 = 3;
/// The writerId and writerSN low word, as loaded, of the message's last DATA_FRAG so far.
const M_WRITER: u32 = 4;
const M_SN: u32 = 5;
/// Samples claimed so far.
const M_CLAIMS: u32 = 6;
const ACCEPT: u32 = u32::MAX;
const DROP: u32 = 0;
/// The kernel's limit on a classic program (`BPF_MAXINSNS`).
const MAX_INSNS: usize = 4096;

/// One instruction whose jump targets are labels, resolved by [`Asm::finish`].
#[derive(Clone, Copy)]
struct Insn {
    code: u16,
    k: u32,
    jt: Option<usize>,
    jf: Option<usize>,
}

#[derive(Default)]
struct Asm {
    insns: Vec<Insn>,
    labels: Vec<Option<usize>>,
}

impl Asm {
    fn label(&mut self) -> usize {
        self.labels.push(None);
        self.labels.len() - 1
    }
    fn labels<const N: usize>(&mut self) -> [usize; N] {
        std::array::from_fn(|_| self.label())
    }
    fn bind(&mut self, l: usize) {
        self.labels[l] = Some(self.insns.len());
    }
    fn op(&mut self, code: u16, k: u32) {
        self.insns.push(Insn {
            code,
            k,
            jt: None,
            jf: None,
        });
    }
    fn jump(&mut self, code: u16, k: u32, jt: usize, jf: usize) {
        self.insns.push(Insn {
            code,
            k,
            jt: Some(jt),
            jf: Some(jf),
        });
    }
    fn ja(&mut self, to: usize) {
        self.insns.push(Insn {
            code: JMP | JA,
            k: 0,
            jt: Some(to),
            jf: None,
        });
    }
    /// `(code, jt, jf, k)` with relative forward offsets.
    fn finish(self) -> Vec<(u16, u8, u8, u32)> {
        let at = |l: usize, i: usize| -> u32 {
            let target = self.labels[l].unwrap_or(usize::MAX);
            // Every jump in the program goes forward, within its iteration (checked by the tests).
            u32::try_from(target.saturating_sub(i + 1)).unwrap_or(u32::MAX)
        };
        self.insns
            .iter()
            .enumerate()
            .map(|(i, n)| {
                if n.code == JMP | JA {
                    (n.code, 0, 0, n.jt.map_or(0, |l| at(l, i)))
                } else {
                    let rel = |l: Option<usize>| {
                        l.map_or(0, |l| u8::try_from(at(l, i)).unwrap_or(u8::MAX))
                    };
                    (n.code, rel(n.jt), rel(n.jf), n.k)
                }
            })
            .collect()
    }
}

/// Branches on the submessage's E flag (bit 0 of the flags at `[X + 1]`): falls through into the
/// big-endian load `be` (then jumps to the returned label), and binds the little-endian path's
/// label; both paths end with X = the cursor.
fn by_byte_order(a: &mut Asm, be: impl FnOnce(&mut Asm), le: impl FnOnce(&mut Asm)) {
    let (le_path, be_path, got) = (a.label(), a.label(), a.label());
    a.op(LD | B | IND, 1);
    a.op(ALU | AND | K, 1);
    a.jump(JMP | JEQ | K, 1, le_path, be_path);
    a.bind(be_path);
    be(a);
    a.ja(got);
    a.bind(le_path);
    le(a);
    a.op(LDX | W | MEM, M_CURSOR);
    a.bind(got);
}

/// Loads into A the 16-bit value at `[X + off]` in the submessage's byte order; leaves X = cursor.
fn load_u16(a: &mut Asm, off: u32) {
    by_byte_order(
        a,
        |a| a.op(LD | H | IND, off),
        |a| {
            a.op(LD | B | IND, off + 1);
            a.op(ALU | LSH | K, 8);
            a.op(ST, M_TMP);
            a.op(LD | B | IND, off);
            a.op(MISC | TAX, 0);
            a.op(LD | W | MEM, M_TMP);
            a.op(ALU | OR | X, 0);
        },
    );
}

/// Jumps to `over` if the 32-bit value at `[X + off]`, in the submessage's byte order, is greater
/// than `limit`, else to `within`; X stays the cursor. Compared byte by byte from the most
/// significant one, so the little-endian case needs no arithmetic (a quarter of the
/// instructions of assembling the value, which matters for the kernel's option-memory limit).
fn u32_greater(a: &mut Asm, off: u32, limit: u32, over: usize, within: usize) {
    let (le_path, be_path) = (a.label(), a.label());
    a.op(LD | B | IND, 1);
    a.op(ALU | AND | K, 1);
    a.jump(JMP | JEQ | K, 1, le_path, be_path);
    a.bind(be_path);
    a.op(LD | W | IND, off);
    a.jump(JMP | JGT | K, limit, over, within);
    a.bind(le_path);
    let bytes = limit.to_be_bytes();
    for (i, &m) in bytes.iter().enumerate() {
        // Byte i of the limit (most significant first) is at off + 3 - i in little-endian order.
        a.op(LD | B | IND, off + 3 - i as u32);
        if i == 3 {
            a.jump(JMP | JGT | K, u32::from(m), over, within);
        } else {
            let equal = a.label();
            let not_greater = a.label();
            a.jump(JMP | JGT | K, u32::from(m), over, not_greater);
            a.bind(not_greater);
            a.jump(JMP | JEQ | K, u32::from(m), equal, within);
            a.bind(equal);
        }
    }
}

/// Saves the cursor X and jumps to `yes` if a submessage header (4 bytes) is left from it, else to
/// `no`; X is then cursor + 4.
fn header_left(a: &mut Asm, yes: usize, no: usize) {
    a.op(STX, M_CURSOR);
    a.op(MISC | TXA, 0);
    a.op(ALU | ADD | K, 4);
    a.op(MISC | TAX, 0);
    a.op(LD | W | LEN, 0);
    a.jump(JMP | JGE | X, 0, yes, no);
}

/// The filter program for `policy`, as `(code, jt, jf, k)` instructions.
pub fn program(policy: &IngressPolicy) -> Vec<(u16, u8, u8, u32)> {
    program_walking(policy, MAX_SUBMESSAGES, false)
}

/// The program walking at most `walk` submessages; a message with more is dropped, or with
/// `open_beyond` let through unchecked beyond the walk.
fn program_walking(
    policy: &IngressPolicy,
    walk: usize,
    open_beyond: bool,
) -> Vec<(u16, u8, u8, u32)> {
    let mut a = Asm::default();
    let (accept, drop) = (a.label(), a.label());
    if policy.loopback_only {
        let (ok, no) = (a.label(), a.label());
        // IPv4 source address: offset 12 of the network header.
        a.op(LD | W | ABS, NET_OFF.wrapping_add(12) as u32);
        a.op(ALU | AND | K, 0xFF00_0000);
        a.jump(JMP | JEQ | K, 0x7F00_0000, ok, no);
        a.bind(no);
        a.op(RET | K, DROP);
        a.bind(ok);
    }
    let (rtps, no) = (a.label(), a.label());
    a.op(LD | W | ABS, UDP_HEADER);
    a.jump(JMP | JEQ | K, RTPS_MAGIC, rtps, no);
    a.bind(no);
    a.op(RET | K, DROP);
    a.bind(rtps);
    // No writer yet, no claim (writerId 0 is refused below, so the first DATA_FRAG counts).
    a.op(LD | IMM, 0);
    a.op(ST, M_WRITER);
    a.op(ST, M_SN);
    a.op(ST, M_CLAIMS);
    a.op(LDX | IMM, UDP_HEADER + RTPS_HEADER);
    for _ in 0..walk {
        // Per submessage, X = its offset. Local copies of the verdicts keep every conditional jump
        // short (8-bit offsets).
        let (here_accept, here_drop) = (a.label(), a.label());
        let [more, frag, advance, zero, four, step, not_pad] = a.labels();
        let [
            not_frag,
            claim_ok,
            high_ok,
            writer_ok,
            same_writer,
            new_claim,
            count,
            counted,
        ] = a.labels();
        // The chain ends cleanly when fewer than 4 bytes (a submessage header) are left.
        header_left(&mut a, more, here_accept);
        a.bind(more);
        a.op(LDX | W | MEM, M_CURSOR);
        a.op(LD | B | IND, 0);
        a.op(ST, M_ID);
        a.jump(JMP | JEQ | K, DATA_FRAG, frag, not_frag);
        a.bind(not_frag);
        a.jump(JMP | JEQ | K, INFO_SRC, count, advance);
        a.bind(frag);
        u32_greater(
            &mut a,
            SAMPLE_SIZE_AT,
            policy.max_sample_bytes,
            here_drop,
            claim_ok,
        );
        // A new sample claimed when the writer or the sequence number differs from the last
        // DATA_FRAG's (raw words: equality needs no byte order).
        a.bind(claim_ok);
        a.op(LD | W | IND, WRITER_SN_HIGH_AT);
        a.jump(JMP | JEQ | K, 0, high_ok, here_drop);
        a.bind(high_ok);
        a.op(LD | W | IND, WRITER_ID_AT);
        a.jump(JMP | JEQ | K, 0, here_drop, writer_ok);
        a.bind(writer_ok);
        a.op(LDX | W | MEM, M_WRITER);
        a.jump(JMP | JEQ | X, 0, same_writer, new_claim);
        a.bind(same_writer);
        a.op(LDX | W | MEM, M_CURSOR);
        a.op(LD | W | IND, WRITER_SN_LOW_AT);
        a.op(LDX | W | MEM, M_SN);
        a.jump(JMP | JEQ | X, 0, counted, new_claim);
        a.bind(new_claim);
        a.op(LDX | W | MEM, M_CURSOR);
        a.op(LD | W | IND, WRITER_ID_AT);
        a.op(ST, M_WRITER);
        a.op(LD | W | IND, WRITER_SN_LOW_AT);
        a.op(ST, M_SN);
        a.bind(count);
        a.op(LD | W | MEM, M_CLAIMS);
        a.op(ALU | ADD | K, 1);
        a.op(ST, M_CLAIMS);
        a.jump(JMP | JGT | K, MAX_CLAIMS, here_drop, counted);
        a.bind(counted);
        a.op(LDX | W | MEM, M_CURSOR);
        a.bind(advance);
        load_u16(&mut a, 2);
        a.jump(JMP | JEQ | K, 0, zero, step);
        // octetsToNextHeader = 0: the last submessage, running to the end of the message — except
        // for PAD and INFO_TS, where it means an empty body (RTPS 2.5 §9.4.5.1.3).
        a.bind(zero);
        a.op(LD | W | MEM, M_ID);
        a.jump(JMP | JEQ | K, PAD, four, not_pad);
        a.bind(not_pad);
        a.jump(JMP | JEQ | K, INFO_TS, four, here_accept);
        a.bind(four);
        a.op(LD | IMM, 0);
        a.bind(step);
        a.op(ALU | ADD | K, 4);
        a.op(ALU | ADD | X, 0);
        a.op(MISC | TAX, 0);
        let next = a.label();
        a.ja(next);
        a.bind(here_accept);
        a.op(RET | K, ACCEPT);
        a.bind(here_drop);
        a.op(RET | K, DROP);
        a.bind(next);
    }
    // The chain must end here: more submessages than the program can walk fail closed (or, in
    // the reduced program of a small option memory, open).
    if open_beyond {
        a.ja(accept);
    } else {
        header_left(&mut a, drop, accept);
    }
    a.bind(accept);
    a.op(RET | K, ACCEPT);
    a.bind(drop);
    a.op(RET | K, DROP);
    a.finish()
}

/// `(descriptor, inode)` of every socket this process has open now (`/proc/self/fd`); a
/// descriptor that closes meanwhile is left out.
pub fn own_sockets() -> Result<Vec<(i32, u64)>> {
    let mut v = Vec::new();
    for entry in std::fs::read_dir("/proc/self/fd").context("listing /proc/self/fd")? {
        let entry = entry.context("listing /proc/self/fd")?;
        let Some(fd) = entry
            .file_name()
            .to_str()
            .and_then(|s| s.parse::<i32>().ok())
        else {
            continue;
        };
        // The descriptor of read_dir itself is gone by now; any other may have closed meanwhile.
        let Ok(meta) = std::fs::metadata(entry.path()) else {
            continue;
        };
        if meta.file_type().is_socket() {
            v.push((fd, std::os::unix::fs::MetadataExt::ino(&meta)));
        }
    }
    Ok(v)
}

/// The walks tried, longest first, when the option memory refuses the full program: down to
/// [`MIN_CLOSED_WALK`] a longer message is dropped; below it (our graph's own datagrams carry up
/// to 27 submessages, measured) it is let through unchecked beyond the walk.
const FALLBACK_WALKS: [usize; 9] = [48, 40, 32, 24, 20, 16, 12, 8, 4];
/// The shortest walk that still drops longer messages.
pub const MIN_CLOSED_WALK: usize = 32;

/// How the filter was attached to a process.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Attached {
    /// IPv4 UDP sockets filtered.
    pub sockets: usize,
    /// Submessages walked (the shortest walk any socket got).
    pub walk: usize,
    /// Whether a message with more submessages than the walk is dropped (else let through).
    pub fails_closed: bool,
    /// The inodes of the filtered sockets (as `/proc/net/udp` lists them), for [`DropWatch`].
    pub inodes: Vec<u64>,
}

/// The kernel's count of datagrams dropped on each of a set of UDP sockets, read from
/// `/proc/net/udp` (its `drops` column: datagrams the socket filter refused, and those that
/// found the receive buffer full). The filter itself cannot log; this is how its drops become
/// visible.
#[derive(Debug)]
pub struct DropWatch {
    inodes: Vec<u64>,
    seen: std::collections::HashMap<u64, u64>,
}

/// One socket's drops since the previous [`DropWatch::poll`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dropped {
    /// The socket's local UDP port.
    pub port: u16,
    /// Datagrams dropped since the previous poll.
    pub datagrams: u64,
}

/// `(inode, local port, drops)` of every IPv4 UDP socket in the text of `/proc/net/udp`.
pub fn parse_proc_udp(text: &str) -> Vec<(u64, u16, u64)> {
    text.lines()
        .skip(1)
        .filter_map(|line| {
            let f: Vec<&str> = line.split_whitespace().collect();
            // sl local_address rem_address st tx:rx tr:when retrnsmt uid timeout inode ref pointer drops
            let port = u16::from_str_radix(f.get(1)?.rsplit_once(':')?.1, 16).ok()?;
            let inode = f.get(9)?.parse().ok()?;
            let drops = f.get(12)?.parse().ok()?;
            Some((inode, port, drops))
        })
        .collect()
}

impl DropWatch {
    /// Watches the sockets `inodes`; drops before this call are not reported.
    pub fn new(inodes: Vec<u64>) -> Self {
        let mut w = DropWatch {
            inodes,
            seen: std::collections::HashMap::new(),
        };
        let _ = w.poll();
        w
    }

    /// The sockets that dropped datagrams since the previous poll (a socket closed meanwhile is
    /// no longer listed). An unreadable `/proc/net/udp` reports nothing.
    pub fn poll(&mut self) -> Vec<Dropped> {
        let Ok(text) = std::fs::read_to_string("/proc/net/udp") else {
            return Vec::new();
        };
        self.take(&text)
    }

    /// [`Self::poll`] on a given text of `/proc/net/udp`.
    pub fn take(&mut self, text: &str) -> Vec<Dropped> {
        let mut out = Vec::new();
        for (inode, port, drops) in parse_proc_udp(text) {
            if !self.inodes.contains(&inode) {
                continue;
            }
            let before = self.seen.insert(inode, drops).unwrap_or(drops);
            if drops > before {
                out.push(Dropped {
                    port,
                    datagrams: drops - before,
                });
            }
        }
        out
    }
}

/// The program as socket2 filters, checked against the kernel's size limit.
fn filters(policy: &IngressPolicy) -> Result<Vec<SockFilter>> {
    walk_filters(policy, MAX_SUBMESSAGES)
}

/// [`filters`] walking `walk` submessages (open beyond it below [`MIN_CLOSED_WALK`]).
fn walk_filters(policy: &IngressPolicy, walk: usize) -> Result<Vec<SockFilter>> {
    let p = program_walking(policy, walk, walk < MIN_CLOSED_WALK);
    anyhow::ensure!(
        p.len() <= MAX_INSNS,
        "the ingress filter has {} instructions, more than the kernel's {MAX_INSNS}",
        p.len()
    );
    Ok(p.into_iter()
        .map(|(code, jt, jf, k)| SockFilter::new(code, jt, jf, k))
        .collect())
}

/// Attaches the filter to one socket.
pub fn attach(socket: SockRef<'_>, policy: &IngressPolicy) -> Result<()> {
    socket
        .attach_filter(&filters(policy)?)
        .context("attaching the ingress filter (SO_ATTACH_FILTER)")
}

/// Attaches the filter to every IPv4 UDP socket this process has open now; returns how many.
///
/// The descriptors are found in `/proc/self/fd` and duplicated with `pidfd_getfd(2)` (Linux ≥ 5.6),
/// so no unsafe code is needed; a filter belongs to the socket, not to the descriptor, so the
/// duplicate is closed again once it is attached.
///
/// The kernel charges a filter to the socket's option memory (`net.core.optmem_max`); when the
/// full program does not fit (20 KiB on kernels before 6.9: ENOMEM), shorter walks are tried
/// ([`FALLBACK_WALKS`]) and the result says which one holds.
pub fn attach_to_process(policy: &IngressPolicy) -> Result<Attached> {
    let walks: Vec<usize> = std::iter::once(MAX_SUBMESSAGES)
        .chain(FALLBACK_WALKS)
        .collect();
    let mut at = 0;
    let mut filters = walk_filters(policy, walks[at])?;
    let me = rustix::process::pidfd_open(
        rustix::process::getpid(),
        rustix::process::PidfdFlags::empty(),
    )
    .context("pidfd_open(self)")?;
    let mut n = 0;
    let mut inodes = Vec::new();
    for (fd, inode) in own_sockets()? {
        let Ok(dup) =
            rustix::process::pidfd_getfd(&me, fd, rustix::process::PidfdGetfdFlags::empty())
        else {
            continue;
        };
        let sock = SockRef::from(&dup);
        if sock.domain().ok() != Some(Domain::IPV4) || sock.r#type().ok() != Some(Type::DGRAM) {
            continue;
        }
        loop {
            match sock.attach_filter(&filters) {
                Ok(()) => break,
                Err(e) if e.raw_os_error() == Some(rustix::io::Errno::NOMEM.raw_os_error()) && at + 1 < walks.len() => {
                    // Too big for the option memory: the next shorter walk, for this socket and
                    // every one after it.
                    at += 1;
                    filters = walk_filters(policy, walks[at])?;
                }
                Err(e) => return Err(e).with_context(|| format!("attaching the ingress filter to descriptor {fd} (SO_ATTACH_FILTER, a walk of {} submessages)", walks[at])),
            }
        }
        n += 1;
        inodes.push(inode);
    }
    Ok(Attached {
        sockets: n,
        walk: walks[at],
        fails_closed: walks[at] >= MIN_CLOSED_WALK,
        inodes,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use std::net::UdpSocket;
    use std::time::Duration;

    const LIMIT: u32 = 1 << 20;

    /// The kernel charges each attached program to the socket's option memory, the old and the
    /// new one together while replacing: the tests attach one at a time.
    static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

    fn policy(loopback_only: bool) -> IngressPolicy {
        IngressPolicy {
            loopback_only,
            max_sample_bytes: LIMIT,
        }
    }

    /// A submessage: id, flags (E = little endian), octetsToNextHeader, body.
    fn sub(id: u8, le: bool, body: &[u8]) -> Vec<u8> {
        let mut v = vec![id, u8::from(le)];
        let n = u16::try_from(body.len()).unwrap();
        v.extend(if le { n.to_le_bytes() } else { n.to_be_bytes() });
        v.extend(body);
        v
    }

    /// A DATA_FRAG body claiming `sample` bytes, with one 64-byte fragment.
    fn datafrag(le: bool, sample: u32) -> Vec<u8> {
        datafrag_of(le, sample, [0, 1, 0, 0xc2], 0, 1)
    }

    /// A DATA_FRAG body of `writer` (the SPDP participant writer above) with writerSN
    /// `high`:`low`.
    fn datafrag_of(le: bool, sample: u32, writer: [u8; 4], high: u32, low: u32) -> Vec<u8> {
        let u16b = |x: u16| if le { x.to_le_bytes() } else { x.to_be_bytes() };
        let u32b = |x: u32| if le { x.to_le_bytes() } else { x.to_be_bytes() };
        let mut b = Vec::new();
        b.extend(u16b(0));
        b.extend(u16b(28));
        b.extend([0, 1, 0, 0xc7]); // reader: SPDP participant reader
        b.extend(writer);
        b.extend(u32b(high)); // writerSN high
        b.extend(u32b(low)); // writerSN low
        b.extend(u32b(1)); // fragmentStartingNum
        b.extend(u16b(1)); // fragmentsInSubmessage
        b.extend(u16b(64)); // fragmentSize
        b.extend(u32b(sample));
        b.extend([0u8; 64]);
        b
    }

    fn message(subs: &[Vec<u8>]) -> Vec<u8> {
        let mut m = b"RTPS\x02\x03\x01\x0f".to_vec();
        m.extend([7u8; 12]);
        for s in subs {
            m.extend(s);
        }
        m
    }

    /// Whether `datagram`, sent over loopback to a socket with the filter, arrives.
    fn passes(p: &IngressPolicy, datagram: &[u8]) -> bool {
        passes_walk(p, MAX_SUBMESSAGES, datagram)
    }

    /// Whether `datagram` arrives at a socket with the program walking `walk` submessages.
    fn passes_walk(p: &IngressPolicy, walk: usize, datagram: &[u8]) -> bool {
        let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
        let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
        SockRef::from(&rx)
            .attach_filter(&walk_filters(p, walk).unwrap())
            .unwrap();
        rx.set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        tx.send_to(datagram, rx.local_addr().unwrap()).unwrap();
        // A marker that always passes, sent after: once it has come, the verdict on the first is in.
        let marker = message(&[]);
        tx.send_to(&marker, rx.local_addr().unwrap()).unwrap();
        let mut buf = vec![0u8; 70_000];
        let n = rx
            .recv(&mut buf)
            .expect("the always-passing marker must arrive");
        if datagram == marker.as_slice() {
            return true;
        }
        if buf[..n] == marker[..] {
            return false;
        }
        assert_eq!(&buf[..n], datagram);
        true
    }

    #[test]
    fn program_fits_the_kernel_and_jumps_forward_within_range() {
        for lo in [false, true] {
            let p = program(&policy(lo));
            assert!(p.len() <= MAX_INSNS, "{} instructions", p.len());
            for (i, &(code, jt, jf, k)) in p.iter().enumerate() {
                if code & 0x07 == JMP {
                    let far = if code == JMP | JA {
                        k as usize
                    } else {
                        usize::from(jt.max(jf))
                    };
                    assert!(i + 1 + far < p.len(), "jump at {i} leaves the program");
                    // A conditional jump whose target did not fit in 8 bits would have been clamped
                    // to 255: none comes near.
                    assert!(code == JMP | JA || far < 200, "jump at {i}: offset {far}");
                }
            }
            assert_eq!(p.last().unwrap(), &(RET | K, 0, 0, DROP));
        }
    }

    #[test]
    fn legitimate_rtps_passes_in_both_byte_orders() {
        let p = policy(true);
        let info_ts = sub(0x09, true, &[1, 0, 0, 0, 2, 0, 0, 0]);
        let data = sub(0x15, true, &[0u8; 120]);
        let heartbeat = sub(0x07, false, &[0u8; 28]);
        assert!(passes(&p, &message(&[])));
        assert!(passes(
            &p,
            &message(&[info_ts.clone(), data.clone(), heartbeat.clone()])
        ));
        for le in [true, false] {
            // A map-sized fragmented sample, the largest the graph sends.
            assert!(passes(
                &p,
                &message(&[info_ts.clone(), sub(0x16, le, &datafrag(le, 10_100))])
            ));
            assert!(passes(&p, &message(&[sub(0x16, le, &datafrag(le, LIMIT))])));
        }
        // INFO_TS with the invalidate flag and PAD have empty bodies (octetsToNextHeader 0) and
        // are followed by more submessages; a last DATA may say 0 to mean "to the end".
        let empty_ts = vec![0x09, 0x03, 0, 0];
        assert!(passes(
            &p,
            &message(&[empty_ts.clone(), vec![0x01, 0x01, 0, 0], data.clone()])
        ));
        let mut last = data.clone();
        last[2] = 0;
        last[3] = 0;
        assert!(passes(&p, &message(&[info_ts, last])));
        // As many submessages as the program walks.
        let many: Vec<Vec<u8>> = (0..MAX_SUBMESSAGES).map(|_| heartbeat.clone()).collect();
        assert!(passes(&p, &message(&many)));
    }

    #[test]
    fn forged_fragments_and_foreign_datagrams_are_dropped() {
        let p = policy(true);
        for le in [true, false] {
            // The attack: one fragment claiming a gigabyte, or 4 GiB − 1, behind other submessages.
            for claim in [LIMIT + 1, 1_000_000_000, u32::MAX] {
                assert!(
                    !passes(&p, &message(&[sub(0x16, le, &datafrag(le, claim))])),
                    "claim {claim} le {le}"
                );
                let pad = vec![0x01, 0x01, 0, 0];
                let dst = sub(0x0e, le, &[9u8; 12]);
                assert!(
                    !passes(
                        &p,
                        &message(&[pad, dst, sub(0x16, le, &datafrag(le, claim))])
                    ),
                    "claim {claim} behind others"
                );
            }
        }
        // The E flag decides the byte order: the bytes 10 00 00 00 claim 268 MB big-endian and
        // 16 bytes little-endian.
        let body = datafrag(false, 0x1000_0000);
        assert!(!passes(&p, &message(&[sub(0x16, false, &body)])));
        assert!(passes(&p, &message(&[sub(0x16, true, &body)])));
        // Not RTPS, truncated, too long a chain.
        assert!(!passes(&p, b"not an rtps message at all"));
        assert!(!passes(&p, b"RTP"));
        let mut cut = message(&[sub(0x16, true, &datafrag(true, 100))]);
        cut.truncate(8 + 20 + 20);
        assert!(!passes(&p, &cut), "a DATA_FRAG cut before its sample size");
        let heartbeat = sub(0x07, true, &[0u8; 28]);
        let many: Vec<Vec<u8>> = (0..=MAX_SUBMESSAGES).map(|_| heartbeat.clone()).collect();
        assert!(!passes(&p, &message(&many)));
    }

    /// One message may claim at most [`MAX_CLAIMS`] samples: consecutive DATA_FRAGs of one
    /// writer and sequence number count once, another writer or sequence number counts again, and
    /// so does an INFO_SRC (after it the same writerId is another writer). A DATA_FRAG of writer
    /// ENTITYID_UNKNOWN, or with a sequence number's high word set, is dropped.
    #[test]
    fn one_message_claims_at_most_two_samples() {
        assert_eq!(MAX_CLAIMS, 2, "the cases below are written for two");
        let p = policy(true);
        let w = [0, 0, 0x12, 0x02];
        for le in [true, false] {
            let frag =
                |writer: [u8; 4], low: u32| sub(0x16, le, &datafrag_of(le, 1000, writer, 0, low));
            let src = sub(0x0c, le, &[2, 3, 1, 15, 9, 9, 9, 9, 9, 9, 9, 9, 9, 9, 9, 9]);
            let ts = sub(0x09, le, &[1, 0, 0, 0, 2, 0, 0, 0]);
            // Fragments of one sample packed together, with other submessages between them.
            let mut packed: Vec<Vec<u8>> = (0..10).map(|_| frag(w, 7)).collect();
            packed.insert(3, ts.clone());
            assert!(passes(&p, &message(&packed)), "le {le}");
            assert!(passes(&p, &message(&[frag(w, 7), frag(w, 8), frag(w, 8)])));
            assert!(!passes(&p, &message(&[frag(w, 7), frag(w, 8), frag(w, 9)])));
            // Back to an earlier sample is a claim again.
            assert!(!passes(&p, &message(&[frag(w, 7), frag(w, 8), frag(w, 7)])));
            // Another writer, the same sequence number.
            let v = [0, 0, 0x13, 0x02];
            assert!(passes(&p, &message(&[frag(w, 7), frag(v, 7)])));
            assert!(!passes(&p, &message(&[frag(w, 7), frag(v, 7), frag(w, 7)])));
            // INFO_SRC counts.
            assert!(passes(&p, &message(&[src.clone(), frag(w, 7), frag(w, 7)])));
            assert!(!passes(
                &p,
                &message(&[frag(w, 7), src.clone(), frag(w, 7), src.clone()])
            ));
            assert!(!passes(&p, &message(&[src.clone(), src.clone(), src])));
            // The attack the bound stops: every claim its own sample, just under the size limit.
            let many: Vec<Vec<u8>> = (0..40)
                .map(|i| sub(0x16, le, &datafrag_of(le, LIMIT, w, 0, i + 1)))
                .collect();
            assert!(!passes(&p, &message(&many)));
            assert!(passes(&p, &message(&many[..2])));
            // Writer unknown; a sequence number of 2^32 or more.
            assert!(!passes(&p, &message(&[frag([0; 4], 7)])));
            assert!(!passes(
                &p,
                &message(&[sub(0x16, le, &datafrag_of(le, 1000, w, 1, 7))])
            ));
        }
    }

    /// The claim is compared byte by byte in little-endian order: at limits whose bytes all
    /// differ, claims one below, at and one above the limit, and claims that differ from it in one
    /// byte only (each way), pass exactly when `claim <= limit` — in both byte orders.
    #[test]
    fn the_sample_size_limit_is_exact_in_both_byte_orders() {
        for limit in [65_536u32, 0x0102_0304, 0x00FF_FF00, 0x7F00_00FF] {
            let p = IngressPolicy {
                loopback_only: false,
                max_sample_bytes: limit,
            };
            let mut claims = vec![limit - 1, limit, limit + 1, u32::MAX, 0];
            for shift in [0, 8, 16, 24] {
                claims.push(limit.wrapping_add(1 << shift));
                claims.push(limit.wrapping_sub(1 << shift));
            }
            for claim in claims {
                for le in [true, false] {
                    let m = message(&[sub(DATA_FRAG as u8, le, &datafrag(le, claim))]);
                    assert_eq!(
                        passes(&p, &m),
                        claim <= limit,
                        "limit {limit:#x}, claim {claim:#x}, little endian {le}"
                    );
                }
            }
        }
    }

    /// The reduced programs of a small option memory: a walk of at least [`MIN_CLOSED_WALK`]
    /// still drops longer messages; a shorter one lets them through unchecked beyond the walk —
    /// legitimate long ones, and (the documented weakness) a forged fragment placed after it —
    /// while a forged fragment within the walk is still dropped.
    #[test]
    fn reduced_walks_fail_closed_down_to_the_minimum_then_open() {
        let p = policy(false);
        let pads = |n: usize| (0..n).map(|_| sub(0x01, true, &[])).collect::<Vec<_>>();
        let forged = sub(DATA_FRAG as u8, true, &datafrag(true, u32::MAX));
        let long = message(&pads(MIN_CLOSED_WALK + 1));
        assert!(
            !passes_walk(&p, MIN_CLOSED_WALK, &long),
            "a closed walk drops a longer message"
        );
        assert!(passes_walk(
            &p,
            MIN_CLOSED_WALK,
            &message(&pads(MIN_CLOSED_WALK))
        ));
        assert!(
            passes_walk(&p, 16, &long),
            "an open walk lets a longer message through"
        );
        let mut after = pads(16);
        after.push(forged.clone());
        assert!(
            passes_walk(&p, 16, &message(&after)),
            "the open walk's weakness, as documented"
        );
        let mut within = pads(3);
        within.push(forged);
        within.extend(pads(20));
        assert!(
            !passes_walk(&p, 16, &message(&within)),
            "a forged fragment within the walk is dropped"
        );
    }

    #[test]
    fn the_source_rule_follows_the_discovery_range() {
        // Over loopback every source is 127.0.0.1; the non-loopback case is exercised by the node
        // test in a namespace with a second address. Here: the rule costs nothing on loopback.
        assert!(passes(&policy(true), &message(&[])));
        assert!(passes(&policy(false), &message(&[])));
    }

    #[test]
    fn attaches_to_this_process_sockets() {
        let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
        let s = UdpSocket::bind("127.0.0.1:0").unwrap();
        let a = attach_to_process(&policy(false)).unwrap();
        assert!(a.sockets >= 1, "found {a:?}");
        let optmem: u64 = std::fs::read_to_string("/proc/sys/net/core/optmem_max")
            .ok()
            .and_then(|t| t.trim().parse().ok())
            .unwrap_or(0);
        if optmem >= 131_072 {
            assert_eq!(
                (a.walk, a.fails_closed),
                (MAX_SUBMESSAGES, true),
                "the full program fits {optmem} bytes of option memory"
            );
        }
        // The socket now drops a forged fragment.
        s.set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        tx.send_to(
            &message(&[sub(0x16, true, &datafrag(true, u32::MAX))]),
            s.local_addr().unwrap(),
        )
        .unwrap();
        tx.send_to(&message(&[]), s.local_addr().unwrap()).unwrap();
        let mut buf = [0u8; 2048];
        let n = s.recv(&mut buf).unwrap();
        assert_eq!(n, 20, "the forged datagram came through");
    }

    /// The kernel counts what the filter drops, per socket, and [`DropWatch`] reports it once.
    #[test]
    fn drops_by_the_filter_are_counted_per_socket() {
        let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
        let s = UdpSocket::bind("127.0.0.1:0").unwrap();
        let port = s.local_addr().unwrap().port();
        let a = attach_to_process(&policy(false)).unwrap();
        let mut watch = DropWatch::new(a.inodes.clone());
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        for _ in 0..3 {
            tx.send_to(b"not rtps", s.local_addr().unwrap()).unwrap();
        }
        tx.send_to(&message(&[]), s.local_addr().unwrap()).unwrap();
        s.set_read_timeout(Some(Duration::from_millis(500)))
            .unwrap();
        let mut buf = [0u8; 2048];
        assert_eq!(
            s.recv(&mut buf).unwrap(),
            20,
            "the RTPS datagram came through"
        );
        let ours: Vec<Dropped> = watch
            .poll()
            .into_iter()
            .filter(|d| d.port == port)
            .collect();
        assert_eq!(ours, vec![Dropped { port, datagrams: 3 }]);
        assert!(watch.poll().iter().all(|d| d.port != port), "reported once");
    }

    #[test]
    fn proc_net_udp_is_parsed() {
        let text = "   sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid  timeout inode ref pointer drops\n\
                    \x20 120: 0100007F:1CE9 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 4242 2 0000000000000000 7\n";
        assert_eq!(parse_proc_udp(text), vec![(4242, 0x1CE9, 7)]);
        let mut w = DropWatch {
            inodes: vec![4242],
            seen: [(4242, 5)].into_iter().collect(),
        };
        assert_eq!(
            w.take(text),
            vec![Dropped {
                port: 0x1CE9,
                datagrams: 2
            }]
        );
        assert_eq!(w.take(text), vec![]);
    }
}
