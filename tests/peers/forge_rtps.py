"""Forged RTPS datagrams against a node (docs/rustdds-datafrag.md). Standard library only.

    forge_rtps.py DOMAIN claim N     N DATA_FRAGs, each a 1,080-byte datagram claiming a 1e9-byte
                                      sample (distinct writer GUIDs), to the domain's SPDP ports
    forge_rtps.py DOMAIN flood N S   N DATA_FRAGs claiming S bytes each (distinct writers)
    forge_rtps.py DOMAIN packed N K S N datagrams of K DATA_FRAGs each, every one claiming S bytes
                                      for a sample of its own (distinct writerSN)
    forge_rtps.py DOMAIN plain N SRC N header-only RTPS messages (harmless) sent from address SRC
    forge_rtps.py DOMAIN fuzz N      N datagrams: half random bytes, half an RTPS header followed by
                                      random submessages (random ids, flags, lengths, claims)

Written from the RTPS 2.5 specification (§8.3.3, §9.4.5.3 DATA_FRAG), independently of rustdds
and of the project's filter.
"""
import random
import socket
import struct
import sys

PB, DG, D0, D1 = 7400, 250, 0, 10  # port base, domain gain, offsets (RTPS 2.5 §9.6.2.3)


def header(prefix: bytes) -> bytes:
    return b"RTPS" + bytes([2, 3, 0x01, 0x0F]) + prefix


def datafrag(claim: int, writer_key: int, frag: int = 1024, sn: int = 1) -> bytes:
    body = struct.pack("<HH", 0, 28)
    body += bytes([0x00, 0x01, 0x00, 0xC7])  # reader: SPDP built-in participant reader
    body += writer_key.to_bytes(3, "big") + bytes([0xC2])
    body += struct.pack("<iI", 0, sn)  # writerSN
    body += struct.pack("<IHHI", 1, 1, frag, claim)
    body += bytes(frag)
    return bytes([0x16, 0x01]) + struct.pack("<H", len(body)) + body


def ports(domain: int) -> list:
    spdp = PB + DG * domain
    # multicast SPDP port, and the unicast SPDP ports of participants 0..3
    return [spdp + D0] + [spdp + D1 + 2 * pid for pid in range(4)]


def main() -> None:
    domain, mode, n = int(sys.argv[1]), sys.argv[2], int(sys.argv[3])
    rng = random.Random(15)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    if mode == "plain":
        s.bind((sys.argv[4], 0))
    targets = ports(domain)
    sent = 0
    for i in range(n):
        prefix = rng.randbytes(12)
        if mode == "claim":
            msgs = [header(prefix) + datafrag(1_000_000_000, i)]
        elif mode == "flood":
            msgs = [header(prefix) + datafrag(int(sys.argv[4]), i)]
        elif mode == "packed":
            k, claim = int(sys.argv[4]), int(sys.argv[5])
            msgs = [header(prefix) + b"".join(datafrag(claim, i, 16, j + 1) for j in range(k))]
        elif mode == "plain":
            msgs = [header(prefix)]
        elif mode == "fuzz":
            if i % 2 == 0:
                msgs = [rng.randbytes(rng.randrange(1, 1400))]
            else:
                m = header(prefix)
                for _ in range(rng.randrange(1, 6)):
                    sid = rng.choice([0x16, 0x15, 0x07, 0x06, 0x09, 0x0E, 0x01, rng.randrange(256)])
                    body = rng.randbytes(rng.randrange(0, 300))
                    if sid == 0x16 and len(body) >= 32:
                        body = body[:28] + struct.pack("<I", rng.choice([rng.randrange(1 << 32), 1_000_000_000])) + body[32:]
                    m += bytes([sid, rng.randrange(256)]) + struct.pack("<H", len(body)) + body
                msgs = [m]
        else:
            raise SystemExit(f"unknown mode {mode}")
        for m in msgs:
            for p in targets:
                try:
                    s.sendto(m, (sys.argv[4] if mode == "plain" else "127.0.0.1", p))
                    sent += 1
                except OSError:
                    pass
    print(f"sent {sent} datagrams")


if __name__ == "__main__":
    main()
