"""``rtctl hil``: plant emulators on real wire protocols, and closed-loop HIL tests.

``rtctl hil serve --profile NAME --link {modbus-tcp,modbus-rtu,can,serial}``
starts the emulator (the profile's plant in real time, served as a drive and
encoder would be) and prints ``READY <url>``: the URL ``rtctl run --io`` takes;
``RELEASED …`` once cyclic exchange began (the plant runs from then on).
It runs until SIGINT / SIGTERM or ``--duration``, then prints ``SUMMARY {json}``
(the plant, the faults injected, the drive's watchdog: trips, when, after how
long a silence).

``rtctl hil test --profile NAME --link L --duration S`` starts the emulator
and ``rtctl run --io URL`` as two processes on loopback, runs the closed loop,
then the same controller on the simulated clock, and reports both side by
side with the scan timing.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading

from rtctl.commands.arguments import check_writable, cpu, loopback_host, number, port, seconds

LINKS = ("modbus-tcp", "modbus-rtu", "can", "serial")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from rtctl_hil.faults import FaultPlan

    sub = parser.add_subparsers(dest="hil_command", metavar="{serve,test}", required=True)
    serve = sub.add_parser("serve", help="start a plant emulator that speaks the link's wire protocol")
    test = sub.add_parser("test", help="run the closed loop against an emulator and compare with simulation")
    for p in (serve, test):
        p.add_argument("--profile", required=True, help="profile name or path")
        p.add_argument("--link", required=True, choices=LINKS)
        p.add_argument("--oversample", type=number("1", 1.0), default=1.0,
                       help="plant ticks per controller scan (>= 1; the plant is also integrated to every read and command)")
        FaultPlan.add_arguments(p)
    serve.add_argument("--host", type=loopback_host, default="127.0.0.1",
                       help="TCP links: loopback address to listen on (127.x.x.x or localhost; not resolved)")
    serve.add_argument("--port", type=port, default=0, help="TCP links: port (0: a free one)")
    serve.add_argument("--duration", type=seconds, help="stop after this many seconds")
    serve.add_argument("--record", metavar="FILE", help="write the true plant trajectory to FILE (.npz)")
    serve.add_argument("--cpu", type=cpu, default=None, help="pin the emulator to this CPU")
    serve.add_argument("--priority", type=int, default=70,
                       help="SCHED_FIFO priority of the emulator, below the runtime's (0: leave the scheduler alone)")
    test.add_argument("--duration", type=seconds, default=10.0, help="closed-loop seconds")
    test.add_argument("--controller", help="one of the profile's controllers (default: the profile's)")
    test.add_argument("--no-rt", action="store_true", help="skip SCHED_FIFO / mlockall in the runtime")
    test.add_argument("--cpu", type=cpu, default=None, help="pin the emulator and the runtime to this one CPU")
    test.add_argument("--json", metavar="FILE", help="also write the report as JSON")
    test.add_argument("--tolerance", type=number("any", 0.0), default=None,
                      help="allowed HIL - sim difference of the pendulum-angle RMS, rad, or for a settle: profile "
                           "of the settling time, s (default: see docs)")


def main(args: argparse.Namespace) -> int:
    from rtctl.plant import require
    from rtctl.profile.loader import load_profile

    require(load_profile(args.profile), f"rtctl hil {args.hil_command}")
    output = args.record if args.hil_command == "serve" else args.json
    if output:  # before the emulator starts, not after the run
        check_writable("--record" if args.hil_command == "serve" else "--json", output)
    if args.hil_command == "serve" and args.port and args.link in ("modbus-tcp", "can"):
        _check_listen(args.host, args.port)
    return serve(args) if args.hil_command == "serve" else closed_loop(args)


def _check_listen(host: str, port: int) -> None:
    """TransportError (one line, exit 3) when ``host:port`` cannot be listened on now (another server has it)."""
    import socket

    from rtctl.errors import TransportError

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)   # as the servers do: TIME_WAIT is no obstacle
        try:
            probe.bind((host, port))
        except OSError as exc:
            raise TransportError(f"--host {host} --port {port}: cannot listen there ({exc.strerror or exc})") from None


def closed_loop(args: argparse.Namespace) -> int:
    """``rtctl hil test``: the closed loop against an emulator, the simulated run, the report."""
    from rtctl_hil.closed_loop import format_report, run_test

    report = run_test(args)
    print(format_report(report))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump(report, handle, indent=2)
    return 0 if report["ok"] else 1


def serve(args: argparse.Namespace) -> int:
    from rtctl import plugins
    from rtctl.profile.loader import load_profile
    from rtctl.transports.link import link_params

    from rtctl_hil.emulator import PlantEmulator
    from rtctl_hil.faults import FaultPlan

    # device threads hand frames to each other: switch the GIL within ~0.1 ms, not 5 ms
    sys.setswitchinterval(1e-4)
    profile = load_profile(args.profile)
    params = link_params(profile, args.link, plugins.params_type("transport", args.link, profile.path), {})
    emulator = PlantEmulator(profile, oversample=args.oversample, faults=FaultPlan.from_args(args))
    stop = threading.Event()

    def ready(url: str) -> None:
        print(f"READY {url}", flush=True)

    def announce_release() -> None:
        if emulator.release_event.wait():
            print("RELEASED (cyclic exchange began; the plant runs)", flush=True)

    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    if args.priority:
        try:  # threads started from here on inherit it
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.priority))
        except (OSError, AttributeError) as error:
            sys.stderr.write(f"rtctl hil serve: warning: SCHED_FIFO {args.priority} refused ({error}); "
                             f"the plant runs SCHED_OTHER\n")
    emulator.start()
    threading.Thread(target=announce_release, name="announce-release", daemon=True).start()
    timer = None
    try:
        if args.link in ("modbus-tcp", "modbus-rtu"):
            from rtctl_hil.modbus_server import serve as serve_modbus

            if args.duration:  # ends the serve as a SIGTERM would; cancelled when a signal ends it first
                timer = threading.Timer(args.duration, os.kill, (os.getpid(), signal.SIGTERM))
                timer.daemon = True
                timer.start()
            serve_modbus(emulator, params, args.link, args.host, args.port, ready,
                         (signal.SIGINT, signal.SIGTERM))
        else:
            for signum in (signal.SIGINT, signal.SIGTERM):
                signal.signal(signum, lambda *_: stop.set())
            device = _start_device(args, emulator, params, profile)
            ready(device.url() if args.link == "can" else f"serial://{device.path}?baud={params.baud}")
            stop.wait(args.duration)
            device.stop()
    finally:
        if timer is not None:
            timer.cancel()
        emulator.stop()
    if args.record:
        emulator.save_record(args.record)
    print("SUMMARY " + json.dumps(emulator.summary()), flush=True)
    return 0


def _start_device(args, emulator, params, profile):
    if args.link == "serial":
        from rtctl_hil.serial_device import SerialBoard

        return SerialBoard(emulator, params)
    from rtctl_hil.cia402_drive import Cia402Drive
    from rtctl_hil.socketcand_server import SocketcandServer

    channel = f"rtctl-hil-{os.getpid()}"
    drive = Cia402Drive(emulator, params, channel)
    server = SocketcandServer(emulator, args.host, args.port, params.channel, channel, drive.service)
    return _CanDevice(server, drive)


class _CanDevice:
    def __init__(self, server, drive) -> None:
        self.server, self.drive = server, drive

    def url(self) -> str:
        return self.server.url()

    def stop(self) -> None:
        self.server.stop()
        self.drive.stop()
