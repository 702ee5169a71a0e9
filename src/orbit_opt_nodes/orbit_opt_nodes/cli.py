"""orbit-opt: the command line, working without ros2cli.

  orbit-opt up [--evaluators N]        start the graph as child processes (Ctrl-C stops all)
  orbit-opt request PROBLEM|FILE [--set k=v ...] [--json]
  orbit-opt define FILE                validate a problem file and add it to the catalogue
  orbit-opt problems [--show NAME]     the catalogue, or one problem as an editable file
  orbit-opt status [RUN_ID]            orbit-opt cancel RUN_ID
  orbit-opt export RESULT|RUN.mcap --format oem|csv
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
import uuid

from . import export_cmd, network

TIMEOUT_GRACE_S = 60.0   # --timeout: how long past the budget before the CLI cancels itself

HERE = os.path.dirname(os.path.abspath(sys.argv[0] if sys.argv and sys.argv[0] else __file__))



def _node_cmd(exe: str, *ros_args: str) -> list:
    path = os.path.join(HERE, exe)
    base = [path] if os.path.exists(path) else [sys.executable, "-m", f"orbit_opt_nodes.{exe}"]
    return base + (["--ros-args", *ros_args] if ros_args else [])


# ---- up -------------------------------------------------------------------------------------
def default_params_file() -> str | None:
    """The installed config/orbit_opt.yaml (None when the package is not installed)."""
    return network.share_file("orbit_opt.yaml")


def cmd_up(args) -> int:
    params = args.params_file or default_params_file()
    if args.params_file and not os.path.exists(args.params_file):
        print(f"orbit-opt up: --params-file: no such file {args.params_file!r}", file=sys.stderr)
        return 2
    pf = ("--params-file", os.path.abspath(params)) if params else ()
    specs = [("problem_server", _node_cmd("problem_server", *pf))]
    specs.append(("de_manager", _node_cmd("de_manager", *pf, "-p",
                                          f"batch_timeout_s:={args.batch_timeout}",
                                          *([] if args.no_record else
                                            ["-p", "wait_for_recorder_s:=10.0"]))))
    if not args.no_refiner:
        specs.append(("refiner", _node_cmd("refiner", *pf)))
    if not args.no_record:
        specs.append(("recorder", _node_cmd("recorder", *pf, "-p",
                                            f"output_dir:={os.path.abspath(args.record)}")))
    for k in range(1, args.evaluators + 1):
        specs.append((f"evaluator_{k}", _node_cmd("evaluator", *pf, "-r",
                                                          f"__node:=evaluator_{k}")))
    if args.peers and args.network != "multihost":
        print("orbit-opt up: --peers needs --network multihost", file=sys.stderr)
        return 2
    if args.discovery_server and args.network != "discovery-server":
        print("orbit-opt up: --discovery-server needs --network discovery-server", file=sys.stderr)
        return 2
    env = network.network_env(dict(os.environ), args.network, args.peers, args.discovery_server)
    if args.network == "discovery-server" and not args.discovery_server:
        try:   # the server first, so the nodes find it when they start
            cmd, server_env = network.discovery_server_command()
        except FileNotFoundError as e:
            print(f"orbit-opt up: {e}", file=sys.stderr)
            return 2
        specs.insert(0, ("discovery_server", cmd))
        envs = {"discovery_server": server_env}
    else:
        envs = {}
    procs = []
    stopping = {"flag": False}

    def reset_child_signals():
        # bash starts background jobs with SIGINT ignored; children must not inherit that
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.setpgrp()
        _die_with_parent()

    def on_signal(signum, frame):
        stopping["flag"] = True

    # installed explicitly: overrides an inherited SIG_IGN for SIGINT
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGHUP, on_signal)
    log_dir = args.log_dir
    if log_dir:
        os.makedirs(log_dir, exist_ok=True)
    for name, cmd in specs:
        out = open(os.path.join(log_dir, f"{name}.log"), "w") if log_dir else None
        procs.append((name, subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT if out else None,
                                             preexec_fn=reset_child_signals,
                                             env=envs.get(name, env))))
        if name == "discovery_server":
            time.sleep(0.5)
    reach = ("this machine only" if args.network == "local" else
             f"hosts that use the discovery server {env['ROS_DISCOVERY_SERVER']}"
             if args.network == "discovery-server" else
             "other hosts too" + (f" (static peers {args.peers})" if args.peers else ""))
    print(f"orbit-opt up: started {', '.join(n for n, _ in specs)} "
          f"(pid {os.getpid()}), reachable from {reach}; Ctrl-C or SIGTERM stops all",
          flush=True)
    code = 0
    while not stopping["flag"]:
        for name, p in procs:
            if p.poll() is not None and name in ("problem_server", "de_manager"):
                print(f"orbit-opt up: {name} exited with {p.returncode}; stopping", flush=True)
                stopping["flag"] = True
                code = 1
        time.sleep(0.2)
    codes = _stop_all(procs)
    bad = {n: c for n, c in codes.items() if c not in (0, None)}
    if bad:
        print("orbit-opt up: non-zero exit: " + ", ".join(f"{n} {c}" for n, c in bad.items()),
              flush=True)
        code = code or 1
    return code


def _die_with_parent() -> None:
    """SIGTERM to this process when `up` ends, even by SIGKILL (Linux PR_SET_PDEATHSIG): a
    node in its own process group would otherwise outlive `up` and keep serving its domain."""
    import ctypes
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _stop_all(procs, grace=10.0) -> dict:
    """SIGINT, then SIGTERM, then SIGKILL to whatever still runs; each child's exit code.
    The recorder goes last, so whatever the other nodes sent before they stopped is still
    read and written. (10 s: on a loaded 2-core machine a node closing its files and threads
    can need more than 5 s, and a SIGKILL would lose them.)"""
    _escalate([(n, p) for n, p in procs if n != "recorder"], grace)
    _escalate([(n, p) for n, p in procs if n == "recorder"], grace)
    for _, p in procs:
        try:
            p.wait(1)
        except subprocess.TimeoutExpired:
            pass
    print("orbit-opt up: all nodes stopped", flush=True)
    return {n: p.returncode for n, p in procs}


def _escalate(procs, grace: float) -> None:
    for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 5.0), (signal.SIGKILL, 2.0)):
        alive = [(n, p) for n, p in procs if p.poll() is None]
        if not alive:
            break
        if sig == signal.SIGTERM:     # stuck after SIGINT: its stacks into its log first
            for name, p in alive:
                print(f"orbit-opt up: {name} still running {grace:.0f} s after SIGINT; "
                      "its thread stacks go to its log", flush=True)
                try:
                    os.kill(p.pid, signal.SIGUSR1)
                except ProcessLookupError:
                    pass
            time.sleep(0.5)
        for _, p in alive:
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                pass
        end = time.time() + wait
        while time.time() < end and any(p.poll() is None for _, p in alive):
            time.sleep(0.05)


# ---- clients ----------------------------------------------------------------------------------
class _Client:
    def __init__(self):
        import rclpy
        self.rclpy = rclpy
        rclpy.init(args=None, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f"orbit_opt_cli_{os.getpid()}")
        self._clients = {}

    def call(self, srv_type, name, request, timeout=30.0, attempt_s=5.0):
        """Call and wait, asking again every attempt_s (common.call_resending); one client
        per service (a new client must be discovered again before its reply arrives)."""
        from . import common
        cli = self._clients.get(name)
        if cli is None:
            cli = self._clients[name] = self.node.create_client(srv_type, name)
        try:
            return common.call_resending(
                self.node, cli, request, timeout, attempt_s,
                on_retry=lambda: print(f"orbit-opt: no reply from {name} in {attempt_s:g} s; "
                                       f"asking again", file=sys.stderr, flush=True))
        except TimeoutError as exc:
            if "not available" in str(exc):
                raise SystemExit(f"orbit-opt: service {name} not available (is `orbit-opt up` "
                                 f"running in this ROS_DOMAIN_ID?)") from None
            raise SystemExit(f"orbit-opt: {exc}") from None

    def close(self):
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def _is_file(problem: str) -> bool:
    """A request names a problem file (rather than a catalogue entry) by its suffix."""
    return problem.endswith((".yaml", ".yml", ".json"))


def _load_file(path: str):
    """The validated problem of a file, or SystemExit with the error (field and line)."""
    from orbit_opt import registry
    from orbit_opt.errors import ProblemError
    try:
        return registry.load_problem_file(path)
    except OSError as exc:
        raise SystemExit(f"orbit-opt: cannot read {path}: {exc.strerror}") from None
    except ProblemError as exc:
        raise SystemExit(f"orbit-opt: {path}: {exc}") from None


def _define(c, path: str, timeout: float, p=None) -> str:
    """Validate the file here (errors with their line), unless p is its problem already,
    then store it in the graph's catalogue; its relative kernel paths are sent resolved.
    Returns the problem's name."""
    from orbit_opt import registry
    from orbit_opt_msgs import srv as S

    from . import common
    p = p if p is not None else _load_file(path)
    text = json.dumps(registry.problem_document(p))
    r = c.call(S.DefineProblem, f"{common.NS}/define_problem",
               S.DefineProblem.Request(problem_file=text), timeout=timeout)
    if not r.ok:
        raise SystemExit(f"orbit-opt: {path}: refused: {r.error}")
    return r.name


def cmd_define(args) -> int:
    from orbit_opt import registry
    p = _load_file(args.file)
    if args.check:
        print(p.name)
    else:
        c = _Client()
        try:
            print(_define(c, args.file, args.service_timeout, p))
        finally:
            c.close()
    for k, v in registry.derived_values(p).items():
        print(f"  derived: definition.{k} = {json.dumps(v)}", file=sys.stderr)
    return 0


def cmd_request(args) -> int:
    from orbit_opt_msgs import msg as M
    from orbit_opt_msgs import srv as S

    from . import common, convert
    c = _Client()
    try:
        if _is_file(args.problem):
            args.problem = _define(c, args.problem, args.service_timeout)
        last = {}
        c.node.create_subscription(M.Convergence, f"{common.NS}/convergence",
                                   lambda m: last.__setitem__(m.run_id, m), common.STREAM)
        stages = {}
        c.node.create_subscription(M.Progress, common.PROGRESS_TOPIC,
                                   lambda m: stages.setdefault(m.run_id, []).append(m),
                                   common.STREAM)
        resp = c.call(S.RequestTransfer, f"{common.NS}/request_transfer",
                      S.RequestTransfer.Request(problem_name=args.problem, overrides=args.set or [],
                                                request_token=uuid.uuid4().hex,
                                                time_budget_s=float(args.timeout)),
                      timeout=args.service_timeout)
        if not resp.accepted:
            print(f"orbit-opt: request rejected: {resp.error}", file=sys.stderr)
            if args.json:
                print(json.dumps({"status": "invalid_request", "error": resp.error}))
            return 2
        run_id = resp.run_id
        print(f"run {run_id}: {args.problem} queued", file=sys.stderr, flush=True)
        if args.no_wait:
            print(run_id)
            return 0
        # the manager ends the run at its budget with the best point; cancel here only if it
        # does not answer well after that (a lost manager)
        t_end = time.time() + args.timeout + TIMEOUT_GRACE_S if args.timeout else None
        next_poll = 0.0
        last_line = None
        result = None
        interrupted = {"flag": False}
        dyn = {"d": ""}          # the run's dynamics, from its status
        signal.signal(signal.SIGINT, lambda *a: interrupted.__setitem__("flag", True))
        while result is None:
            c.rclpy.spin_once(c.node, timeout_sec=0.1)
            conv = last.get(run_id)
            for pm in stages.pop(run_id, []):
                line = _progress_line(pm)
                if line:
                    print(("\r" if sys.stderr.isatty() else "") + line, file=sys.stderr, flush=True)
            if conv is not None and sys.stderr.isatty():
                print(f"\r  gen {conv.generation:5d}  evals {conv.evaluations:8d}  "
                      f"{_best(dyn['d'], conv.best_j_mod)}  "
                      f"{conv.evaluations_per_s:7.0f} eval/s  {conv.elapsed_s:6.0f} s",
                      end="", file=sys.stderr, flush=True)
            if interrupted["flag"]:
                c.call(S.CancelRun, f"{common.NS}/cancel", S.CancelRun.Request(run_id=run_id))
                interrupted["flag"] = False
                print(f"\nrun {run_id}: cancel requested", file=sys.stderr)
            if time.time() >= next_poll:
                next_poll = time.time() + 1.0
                g = c.call(S.GetResult, f"{common.NS}/get_result", S.GetResult.Request(run_id=run_id))
                if g.found and g.runs:
                    dyn["d"] = g.runs[0].dynamics
                if g.found and g.runs and g.runs[0].state in ("done", "cancelled", "failed"):
                    result = g.result
                elif g.found and g.runs and not sys.stderr.isatty() and conv is not None:
                    line = (conv.generation // 100, g.runs[0].state)
                    if line != last_line:   # a log line per 100 generations or state change
                        last_line = line
                        print(f"  gen {conv.generation} {_best(dyn['d'], conv.best_j_mod)} "
                              f"[{g.runs[0].state}]", file=sys.stderr, flush=True)
            if t_end and time.time() > t_end:
                c.call(S.CancelRun, f"{common.NS}/cancel", S.CancelRun.Request(run_id=run_id))
                print(f"\nrun {run_id}: no result {TIMEOUT_GRACE_S:g} s after its time budget; "
                      f"cancelled", file=sys.stderr)
                t_end = None
        print("", file=sys.stderr)
        d = convert.result_to_dict(result)
        d["log_file"] = _log_file(c, run_id)
        _print_result(d)
        if args.json:
            print(json.dumps(d, sort_keys=True))
        return 0 if d["status"] in ("success", "not_converged") else 1
    finally:
        c.close()


def _best(dynamics: str, cost: float) -> str:
    """The DE's best cost in its dynamics' terms: J_mod (paper 000), or the energy-optimal
    m_f that paper 001's multistep DE maximises (its cost is minus that)."""
    if dynamics in ("", "mee"):
        return f"best J_mod {cost:.3e}"
    return f"best energy m_f {-cost:.3f} kg" if cost < 0 else "no converged row yet"


def _progress_line(pm) -> str | None:
    """A line per multistart / min-time / free-time step and every 25th family point."""
    v = dict(zip(pm.names, pm.values))
    if pm.stage == "family" and pm.index % 25:
        return None
    body = "  ".join(f"{k} {x:.6g}" for k, x in v.items())
    return f"  [{pm.source}] {pm.stage} {pm.job}:{pm.index}  {body}"


def _log_file(c, run_id: str) -> str:
    """Where the recorder writes this run ("" when no recorder answers)."""
    from rcl_interfaces.srv import GetParameters
    cli = c.node.create_client(GetParameters, "/recorder/get_parameters")
    if not cli.wait_for_service(timeout_sec=2.0):
        return ""
    fut = cli.call_async(GetParameters.Request(names=["output_dir"]))
    c.rclpy.spin_until_future_complete(c.node, fut, timeout_sec=5.0)
    if not fut.done() or fut.result() is None or not fut.result().values:
        return ""
    return os.path.join(fut.result().values[0].string_value, f"{run_id}.mcap")


def _print_result(d: dict):
    print(f"run {d['run_id']} ({run_name(d['problem'], d.get('overrides'))}): {d['status']}"
          + (f" - {d['error']}" if d["error"] else ""), file=sys.stderr)
    if "m_f_kg" in d:   # paper 001 records (any dynamics): m_f and TOF
        print(f"  m_f = {d['m_f_kg']:.4f} kg of {d['spacecraft']['m0_kg']:g} kg   TOF = "
              f"{d['tf_s'] / 86400.0:.4f} d   powered arcs = {d['powered_arcs']}",
              file=sys.stderr)
    elif d["parameters"]:
        print(f"  t_f = {d['tf_s']:.1f} s   x7f = {d['x7f']:.5f}   J_mod = {d['J_mod']:.3e}   "
              f"powered arcs = {d['powered_arcs']}   H_f = {d['H_f']:.2e}", file=sys.stderr)
        if d["residuals"]:
            print("  residuals: " + ", ".join(f"{k} {v:.2e}" for k, v in d["residuals"].items()),
                  file=sys.stderr)
    if d["parameters"]:
        print("  chi: " + ", ".join(f"{k} {v:.6g}" for k, v in d["parameters"].items()),
              file=sys.stderr)
        print(f"  {d['evaluations']} evaluations, {d['generations']} generations, "
              f"{d['wall_time_s']:.1f} s, method {d.get('method') or '?'}", file=sys.stderr)
    if d.get("log_file"):
        print(f"  log: {d['log_file']}", file=sys.stderr)


def cmd_status(args) -> int:
    from orbit_opt_msgs import srv as S

    from . import common
    c = _Client()
    try:
        g = c.call(S.GetResult, f"{common.NS}/get_result", S.GetResult.Request(run_id=args.run_id or ""))
        if not g.found:
            print(f"orbit-opt: {g.error}", file=sys.stderr)
            return 2
        for r in g.runs:
            print(f"{r.run_id}  {run_name(r.problem, r.overrides):30s} {r.state:24s} "
                  f"gen {r.generation:6d}  "
                  f"evals {r.evaluations:9d}  {_best(r.dynamics, r.best_j_mod)}  "
                  f"{r.elapsed_s:8.1f} s")
        return 0
    finally:
        c.close()


def cmd_cancel(args) -> int:
    from orbit_opt_msgs import srv as S

    from . import common
    c = _Client()
    try:
        r = c.call(S.CancelRun, f"{common.NS}/cancel", S.CancelRun.Request(run_id=args.run_id))
        print(f"{args.run_id}: {'cancelling' if r.ok else r.error}")
        return 0 if r.ok else 2
    finally:
        c.close()


def cmd_problems(args) -> int:
    if args.show or args.schema:
        return _show(args)
    from orbit_opt_msgs import srv as S

    from . import common
    c = _Client()
    try:
        r = c.call(S.ListProblems, f"{common.NS}/list_problems", S.ListProblems.Request(),
                   timeout=args.service_timeout)
        for p in r.problems:
            print(f"{p.name:22s} {p.description}")
        return 0
    finally:
        c.close()


def _show(args) -> int:
    """A built-in problem as an editable YAML file, or the JSON Schema of a dynamics' files."""
    from orbit_opt import catalogue, registry, schema
    if args.schema:
        if args.schema not in registry.LOADERS:
            print(f"orbit-opt: unknown dynamics {args.schema!r}; expected one of "
                  f"{', '.join(registry.LOADERS)}", file=sys.stderr)
            return 2
        print(json.dumps(registry.json_schema(args.schema), indent=2))
        return 0
    from orbit_opt.errors import ProblemError
    try:
        p = catalogue.builtin(args.show)
    except ProblemError as exc:
        print(f"orbit-opt: {exc}", file=sys.stderr)
        return 2
    header = (f"{p.name}: a problem file (docs/problem-files.md); edit it, give it a name of "
              f"your own,\nthen `orbit-opt request FILE`.")
    derived = registry.derived_values(p)
    if derived:
        header += "\nDerived from the definition while left out (set one to fix it):\n" + \
            "\n".join(f"  definition.{k}: {json.dumps(v)}" for k, v in derived.items())
    print(schema.to_yaml(registry.problem_document(p), header=header), end="")
    return 0


def cmd_report(args) -> int:
    from .report import report
    from .runlog import LogError
    try:
        s = report(args.log, args.out)
    except LogError as exc:
        print(f"orbit-opt report: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {len(s['figures'])} figures and summary.md/json to {args.out}")
    return 0


def cmd_runs(args) -> int:
    from .report import list_runs
    rows = list_runs(args.dir)
    if args.json:
        print(json.dumps(rows))
        return 0
    if not rows:
        print(f"no run logs in {args.dir}")
    for r in rows:
        if r.get("recording"):
            print(f"{r['file']:24s} recording")
        elif "log_error" in r:
            print(f"{r['file']:24s} unreadable: {r['log_error']}")
        elif "status" in r:
            print(f"{r['file']:24s} {run_name(r['problem'], r.get('overrides')):30s} "
                  f"{r['status']:14s} {headline(r)}  {r['wall_time_s']:.0f} s")
        else:
            print(f"{r['file']:24s} (no result yet, {r['messages_convergence']} generations)")
    return 0


def run_name(problem: str, overrides) -> str:
    """A run's own problem name: its problem's, marked when overrides changed it."""
    n = len(overrides or ())
    return problem if not n else f"{problem}+{n} override{'s' * (n > 1)}"


def headline(d: dict) -> str:
    """A result's figures in its dynamics' own terms: m_f [kg] and TOF [d] for paper 001's
    problems, x7f, t_f [s] and J_mod for paper 000's."""
    if "m_f_kg" in d:
        return (f"m_f {d['m_f_kg']:.4f} kg  TOF {d['tf_s'] / 86400.0:.3f} d  "
                f"arcs {d['powered_arcs']}")
    if not d.get("parameters") and not d.get("x7f"):
        return "no point"
    return (f"x7f {d['x7f']:.5f}  t_f {d['tf_s']:.1f} s  J_mod {d['J_mod']:.2e}  "
            f"arcs {d['powered_arcs']}")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="orbit-opt", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    up = sub.add_parser("up", help="start the ROS graph (problem server, manager, refiner, evaluators)")
    up.add_argument("--evaluators", type=int, default=2)
    up.add_argument("--no-refiner", action="store_true")
    up.add_argument("--record", metavar="DIR", default="runs",
                    help="the recorder writes DIR/<run_id>.mcap (default: runs)")
    up.add_argument("--no-record", action="store_true", help="do not start the recorder")
    up.add_argument("--log-dir", default=None, help="write each node's output to DIR/<node>.log")
    up.add_argument("--batch-timeout", type=float, default=60.0,
                    help="seconds before an unanswered batch is re-dispatched")
    up.add_argument("--network", choices=network.MODES, default="local",
                    help="local (default): the graph is reachable from this machine only; "
                         "multihost: evaluators on other hosts may join (docs/multihost.md); "
                         "discovery-server: they join through a Fast DDS Discovery Server, "
                         "for large graphs (docs/scale.md)")
    up.add_argument("--peers", default=None, metavar="HOST;HOST",
                    help="multihost without multicast: the other hosts (ROS_STATIC_PEERS)")
    up.add_argument("--discovery-server", default=None, metavar="HOST:PORT",
                    help="discovery-server mode: use this server (ROS_DISCOVERY_SERVER) "
                         f"instead of starting one here on port {network.DISCOVERY_PORT}")
    up.add_argument("--params-file", default=None, metavar="FILE",
                    help="the graph's parameter file, one block per node (default: the "
                         "installed config/orbit_opt.yaml); the options above override it")
    up.set_defaults(fn=cmd_up)
    rq = sub.add_parser("request", help="request a transfer and follow it to the result")
    rq.add_argument("problem", help="a catalogue name, or a problem file (.yaml/.yml/.json), "
                                    "which is defined first")
    rq.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="override a setting, e.g. de.max_generations=5 (repeatable)")
    rq.add_argument("--json", action="store_true", help="print the result as one JSON line last")
    rq.add_argument("--no-wait", action="store_true", help="print the run id and return")
    rq.add_argument("--timeout", type=float, default=0.0, metavar="S",
                    help="the run's time budget: it ends after S seconds as not_converged with "
                         "the best point found so far (0: none)")
    rq.add_argument("--service-timeout", type=float, default=60.0)
    rq.set_defaults(fn=cmd_request)
    st = sub.add_parser("status", help="status of one run or of all runs")
    st.add_argument("run_id", nargs="?")
    st.set_defaults(fn=cmd_status)
    ca = sub.add_parser("cancel", help="cancel a run")
    ca.add_argument("run_id")
    ca.set_defaults(fn=cmd_cancel)
    df = sub.add_parser("define", help="validate a problem file and add it to the catalogue")
    df.add_argument("file")
    df.add_argument("--check", action="store_true",
                    help="validate only, here, without the graph")
    df.add_argument("--service-timeout", type=float, default=60.0)
    df.set_defaults(fn=cmd_define)
    pr = sub.add_parser("problems", help="list the problem catalogue")
    pr.add_argument("--show", metavar="NAME", help="print a built-in problem as a problem file")
    pr.add_argument("--schema", metavar="DYNAMICS",
                    help="print the JSON Schema of a dynamics' problem files")
    pr.add_argument("--service-timeout", type=float, default=30.0)
    pr.set_defaults(fn=cmd_problems)
    rp = sub.add_parser("report", help="figures and summary of a run, from its MCAP log")
    rp.add_argument("log")
    rp.add_argument("--out", required=True)
    rp.set_defaults(fn=cmd_report)
    rn = sub.add_parser("runs", help="list recorded runs with their headline numbers")
    rn.add_argument("--dir", default="runs")
    rn.add_argument("--json", action="store_true")
    rn.set_defaults(fn=cmd_runs)
    export_cmd.add_parser(sub)
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.cmd == "up" and args.evaluators < 0:
        raise SystemExit("orbit-opt up: --evaluators must be >= 0")
    return args.fn(args)


if __name__ == "__main__":
    sys.exit(main())
