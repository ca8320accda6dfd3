#!/usr/bin/env python3
"""A stand-in for cdb.exe that behaves as cdb does, in the ways aclight relies on.

It records its argv (FAKE_CDB_ARGV), replays a saved capture (FAKE_CDB_SOURCE) into the
-logo file slowly and in pieces that cut lines in half, the way a live log grows, and echoes
what it writes to its standard output as cdb does. FAKE_CDB_MODE picks how it behaves:

  replay       write the log and exit 0 (the session ends by itself)
  interactive  write the log, then keep "running the target" until it gets a break-in
               (SIGINT); then prompt and read commands from standard input, recording them
               (FAKE_CDB_STDIN); `qd` detaches and exits 0, `q` exits 0 too (killing the
               target, which the recorded commands let a test tell apart)
  hang         write the log, then ignore break-ins and standard input forever
  stuck        never write the log (stuck loading symbols), ignoring break-ins; `qd` on
               standard input still ends it
  attach-fail  print cdb's attach failure and exit 1 without a log
  errors       as interactive, with cdb's error lines in the output and the log
  die          write half the log, then exit 3
"""

import json
import os
import signal
import sys
import time

BROKEN = False


def on_break(signum, frame):
    global BROKEN
    BROKEN = True


def say(text, log=None):
    sys.stdout.write(text + "\n")
    sys.stdout.flush()
    if log is not None:
        log.write((text + "\r\n").encode("cp1252"))
        log.flush()


def replay(log_path, fraction=1.0, extra=(), live=False):
    data = open(os.environ["FAKE_CDB_SOURCE"], "rb").read()
    if live:  # a session still running has not printed its end yet
        data = b"".join(line for line in data.splitlines(keepends=True)
                        if not line.startswith((b"quit:", b"Closing open log file")))
    data = data[: int(len(data) * fraction)]
    piece = max(1, len(data) // 25)
    with open(log_path, "wb") as out:
        for line in extra:
            say(line, out)
        for start in range(0, len(data), piece):
            out.write(data[start : start + piece])
            out.flush()
            time.sleep(0.01)
    return log_path


def main() -> int:
    argv = sys.argv[1:]
    with open(os.environ["FAKE_CDB_ARGV"], "w", encoding="utf-8") as out:
        json.dump(argv, out)
    mode = os.environ.get("FAKE_CDB_MODE", "replay")
    say("Microsoft (R) Windows Debugger Version 10.0.22621.2428 X86")
    if mode == "attach-fail":
        say(f"Cannot debug pid {argv[argv.index('-p') + 1]}, Win32 error 0n87")
        say('    "The parameter is incorrect."')
        return 1
    log = argv[argv.index("-logo") + 1]
    if mode == "stuck":
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        for line in sys.stdin:
            if line.strip() == "qd":
                return 0
        return 0
    if mode == "hang":
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        replay(log, live=True)
        while True:
            time.sleep(0.1)
    signal.signal(signal.SIGINT, on_break)
    if mode == "die":
        replay(log, fraction=0.5)
        return 3
    errors = ("Syntax error at 'dd poi(@esp+8'", "Couldn't resolve error at 'acclient!Render::world_lights'")
    replay(log, extra=errors if mode == "errors" else (), live=mode != "replay")
    if mode == "replay":
        return 0
    while not BROKEN:
        time.sleep(0.02)
    say("(1a2c.3f8): Break instruction exception - code 80000003 (first chance)")
    sys.stdout.write("0:000> ")
    sys.stdout.flush()
    received = []
    for line in sys.stdin:
        received.append(line.strip())
        with open(os.environ["FAKE_CDB_STDIN"], "w", encoding="utf-8") as out:
            json.dump(received, out)
        if line.strip() in ("qd", "q"):
            say("quit:")
            return 0
        sys.stdout.write("0:000> ")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
