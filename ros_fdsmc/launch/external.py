"""External nodes (``ros-fdsmc run --external NODE``): graph nodes the user starts (no rclpy).

The launcher starts every other node of the graph and first waits, with a one-shot peer probe
(``python -m ros_fdsmc.nodes.probe --peers NODE --query-param controller_name``), until a
node of each external name is on the run's ROS domain; the probe also reads the node's
``controller_name`` parameter through its parameter service. The bag's run configuration
then labels the run: ``external`` lists ``{"node", "controller_name"}`` per external node,
and an external ``controller`` replaces the ``controller`` entry by ``{"type": "external",
"node", "controller_name", "delay_placement"}`` (what ``ros-fdsmc analyze`` writes into
``metrics.json`` and the report). The external nodes are then peers like those of a split
run (``docs/multihost.md``): the clock and the recorder wait for them like for any consumer,
and a stall names them.
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ros_fdsmc.errors import PeersMissingError
from ros_fdsmc.protocol.status import read_status

if TYPE_CHECKING:  # pragma: no cover
    from ros_fdsmc.launch.options import GraphOptions

#: Process name (log, status ``external.json``) of the one-shot probe for external nodes.
EXTERNAL_PROBE = "external_probe"
#: The parameter an external node may declare to name its control law.
CONTROLLER_NAME = "controller_name"
def graph_options(opts: GraphOptions) -> GraphOptions:
    """The options the launcher's own nodes run with: with an external ``controller`` the
    configured one (``--controller``, ``--controller-module``) is irrelevant, so the graph is
    configured as for ``pd`` (no diagnostics topic is expected; the delay placement is
    kept)."""
    if "controller" not in opts.external:
        return opts
    return replace(opts, controller="pd", controller_module="")


def probe_command(opts: GraphOptions, workdir: Path) -> list[str]:
    """Command line of the one-shot probe: wait for the external nodes, read their labels."""
    return [sys.executable, "-m", "ros_fdsmc.nodes.probe", "--peers", ",".join(opts.external),
            "--status", str(workdir / "external.json"), "--query-param", CONTROLLER_NAME]


def wait_for_external(proc: subprocess.Popen, opts: GraphOptions, workdir: Path,
                      domain_id: int) -> dict[str, Any]:
    """Wait until the probe ``proc`` found the external nodes (it then exits 0); return
    ``{node: controller_name or None}``.

    Raises
    ------
    PeersMissingError
        Not every external node appeared within ``opts.peer_timeout`` s (the probe is
        stopped; the message names the missing nodes and the domain).
    """
    names = ", ".join(n.replace("_", "-") for n in opts.external)
    print(f"ros-fdsmc run: waiting for external node(s) {names} on ROS domain {domain_id}",
          file=sys.stderr, flush=True)
    status = workdir / "external.json"
    try:
        rc = proc.wait(timeout=opts.peer_timeout)
    except subprocess.TimeoutExpired:
        rc = None
    state = read_status(status, {})
    if rc != 0 or not state.get("found"):
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        missing = state.get("missing") or list(opts.external)
        raise PeersMissingError(
            f"external node(s) {', '.join(m.replace('_', '-') for m in missing)} never "
            f"appeared within {opts.peer_timeout:g} s on ROS domain {domain_id} (discovery "
            f"{opts.discovery}); start them with ROS_DOMAIN_ID={domain_id} (or pass "
            "--domain-id) or raise --peer-timeout", list(missing))
    params = state.get("params", {})
    return {n: params.get(n, {}).get(CONTROLLER_NAME) for n in opts.external}


def label_run_config(params: dict, opts: GraphOptions, labels: dict[str, Any]) -> dict:
    """The recorder's parameters ``params`` with the run configuration labelled (module
    docstring); ``labels`` as returned by :func:`wait_for_external`."""
    config = json.loads(params["run_config"])
    config["external"] = [{"node": n, CONTROLLER_NAME: labels.get(n)} for n in opts.external]
    if "controller" in opts.external:
        config["controller"] = {"type": "external", "node": "controller",
                                CONTROLLER_NAME: labels.get("controller"),
                                "delay_placement": opts.delay_placement}
    config["graph"]["external"] = list(opts.external)
    return {**params, "run_config": json.dumps(config, sort_keys=True, default=str)}


def stall_note(external: tuple[str, ...]) -> str:
    """What the stall error adds about the external nodes (which the launcher cannot poll)."""
    if not external:
        return ""
    return ("; external node(s) not started here, possibly not answering: "
            + ", ".join(repr(n) for n in external))
