"""A TCP relay that adds delay with jitter: what ``tc netem delay 200ms 50ms`` would do, in userspace.

This kernel has no ``netem`` qdisc, so the delay cells put this relay between two routers: router B
connects to the relay, the relay to router A. Every chunk read in either direction is written on after
``delay ± jitter`` milliseconds (uniform, seeded), but never before the chunk read before it, so the
byte stream keeps its order as TCP requires (the jitter shows as uneven gaps, not as reordering).

    python -m fleet.chaos.relay --listen 127.0.0.1:7500 --to 198.18.7.1:7447 --delay-ms 200 --jitter-ms 50

It prints ``relay ready on HOST:PORT`` once it listens.
"""

from __future__ import annotations

import argparse
import asyncio
import random
import signal
import sys

CHUNK = 65536


def _endpoint(text: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit() or not 0 < int(port) < 65536:
        raise argparse.ArgumentTypeError(f"{text!r}: expected HOST:PORT")
    return host, int(port)


class Relay:
    """Accepts connections and pipes each to ``target`` with the added delay, in both directions."""

    def __init__(self, target: tuple[str, int], delay_s: float, jitter_s: float, seed: int = 0) -> None:
        self.target = target
        self.delay_s = delay_s
        self.jitter_s = jitter_s
        self.rng = random.Random(seed)
        self.connections = 0

    def _delay(self) -> float:
        return max(0.0, self.delay_s + self.rng.uniform(-self.jitter_s, self.jitter_s))

    async def _pipe(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        loop = asyncio.get_running_loop()
        queue: asyncio.Queue[tuple[float, bytes]] = asyncio.Queue()

        async def deliver() -> None:
            while True:
                due, data = await queue.get()
                if not data:
                    break
                wait = due - loop.time()
                if wait > 0:
                    await asyncio.sleep(wait)
                writer.write(data)
                await writer.drain()

        sender = asyncio.create_task(deliver())
        last_due = 0.0
        try:
            while data := await reader.read(CHUNK):
                last_due = max(last_due, loop.time() + self._delay())
                queue.put_nowait((last_due, data))
        except (ConnectionError, OSError):
            pass
        finally:
            queue.put_nowait((last_due, b""))
            try:
                await sender
            except (ConnectionError, OSError):
                pass
            writer.close()

    async def handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.connections += 1
        try:
            up_reader, up_writer = await asyncio.open_connection(*self.target)
        except OSError:
            writer.close()
            return
        await asyncio.gather(self._pipe(reader, up_writer), self._pipe(up_reader, writer), return_exceptions=True)


async def serve(listen: tuple[str, int], relay: Relay, stop: asyncio.Event) -> None:
    server = await asyncio.start_server(relay.handle, *listen)
    print(f"relay ready on {listen[0]}:{listen[1]} -> {relay.target[0]}:{relay.target[1]}, "
          f"delay {relay.delay_s * 1000:g} ms ± {relay.jitter_s * 1000:g} ms", flush=True)  # fmt: skip
    async with server:
        await stop.wait()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m fleet.chaos.relay", description=__doc__.splitlines()[0])
    p.add_argument("--listen", type=_endpoint, required=True)
    p.add_argument("--to", type=_endpoint, required=True)
    p.add_argument("--delay-ms", type=float, default=200.0)
    p.add_argument("--jitter-ms", type=float, default=50.0)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    if not (0 <= args.delay_ms <= 60_000 and 0 <= args.jitter_ms <= args.delay_ms):
        print("error: give 0 <= --jitter-ms <= --delay-ms <= 60000", file=sys.stderr)
        return 2

    async def run() -> None:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)
        await serve(args.listen, Relay(args.to, args.delay_ms / 1000, args.jitter_ms / 1000, args.seed), stop)

    try:
        asyncio.run(run())
    except OSError as exc:
        print(f"error: cannot listen on {args.listen[0]}:{args.listen[1]}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
