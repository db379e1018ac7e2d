"""SUMO networks of the traffic tasks, written as plain XML and built at run time with ``netconvert``.

A :class:`NetworkSpec` holds the plain node, edge and connection files (and the routes and
flows) of one network as text. :func:`build` writes them, runs SUMO's own ``netconvert`` (from
the ``eclipse-sumo`` wheel, found by ``sumolib.checkBinary`` without SUMO_HOME) and returns the
paths of the ``.net.xml`` and ``.rou.xml`` files. The result is cached on disk under the
temporary directory, keyed by a hash of the files' text and netconvert's path, so a network is
built once per machine and every worker process reuses it (a directory is renamed into place
only when complete, so concurrent builders cannot see half a network).

:func:`grid_network` and :func:`bottleneck_network` are the two networks of docs/specification.md §5.5–§5.6 (FLOW's
2×2 traffic-light grid and its bottleneck at scaling 1).

Missing tools and failed builds raise :class:`~spacerl.errors.SpaceRLError` with one line that
says what failed and how to fix it.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from spacerl.errors import SpaceRLError

INSTALL_HINT = "pip install eclipse-sumo libsumo (the SUMO wheels; no system SUMO or SUMO_HOME needed)"


def find_binary(name: str) -> str:
    """The path of SUMO's ``name`` (``netconvert``, ``sumo``, ``sumo-gui``) or a clear error."""
    try:
        import sumolib
    except ImportError:
        raise SpaceRLError(f"the traffic tasks need SUMO: {INSTALL_HINT}") from None
    path = sumolib.checkBinary(name)
    if not (os.path.isfile(path) and os.access(path, os.X_OK)):
        found = shutil.which(name)
        if found is None:
            raise SpaceRLError(f"SUMO's {name} was not found (sumolib looked for {path!r}): {INSTALL_HINT}")
        path = found
    return path


@dataclass(frozen=True)
class NetworkSpec:
    """The plain XML of one network: nodes, edges, connections, routes/flows, netconvert options."""

    name: str
    nodes: str
    edges: str
    connections: str
    routes: str
    options: tuple[str, ...] = ()
    #: facts the environment reads without parsing the built network (lists, lengths, ...)
    meta: dict = field(default_factory=dict, compare=False, hash=False)

    def digest(self, netconvert: str) -> str:
        h = hashlib.sha256()
        for part in (self.name, self.nodes, self.edges, self.connections, self.routes, *self.options, netconvert):
            h.update(part.encode())
            h.update(b"\0")
        return h.hexdigest()[:16]


@dataclass(frozen=True)
class BuiltNetwork:
    spec: NetworkSpec
    net_file: Path
    route_file: Path


def cache_root() -> Path:
    return Path(tempfile.gettempdir()) / f"spacerl-sumo-{os.getuid() if hasattr(os, 'getuid') else 'user'}"


_BUILT: dict[str, BuiltNetwork] = {}


def build(spec: NetworkSpec, netconvert: str | None = None) -> BuiltNetwork:
    """Build ``spec`` with netconvert (once per machine: the result is cached on disk)."""
    netconvert = netconvert or find_binary("netconvert")
    key = f"{spec.name}-{spec.digest(netconvert)}"
    if key in _BUILT and _BUILT[key].net_file.is_file():
        return _BUILT[key]
    root = cache_root()
    final = root / key
    net_file, route_file = final / f"{spec.name}.net.xml", final / f"{spec.name}.rou.xml"
    if not net_file.is_file():
        root.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix=f".{key}-", dir=root))
        try:
            files = {"nod": spec.nodes, "edg": spec.edges, "con": spec.connections}
            for ext, text in files.items():
                (work / f"{spec.name}.{ext}.xml").write_text(text)
            (work / f"{spec.name}.rou.xml").write_text(spec.routes)
            cmd = [netconvert, "--node-files", f"{spec.name}.nod.xml", "--edge-files", f"{spec.name}.edg.xml",
                   "--connection-files", f"{spec.name}.con.xml", "--output-file", f"{spec.name}.net.xml",
                   "--no-warnings", "true", *spec.options]
            try:
                proc = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=120)
            except (OSError, subprocess.SubprocessError) as exc:
                raise SpaceRLError(f"netconvert could not run ({exc}); reinstall SUMO: {INSTALL_HINT}") from None
            if proc.returncode != 0 or not (work / f"{spec.name}.net.xml").is_file():
                lines = [ln.strip() for ln in (proc.stderr + proc.stdout).splitlines() if ln.strip()]
                why = lines[-1] if lines else f"exit status {proc.returncode}"
                raise SpaceRLError(f"netconvert failed to build the {spec.name} network: {why} "
                                   f"(the plain XML is in {work})")
            try:
                os.replace(work, final)  # atomic; another process may have won the race
            except OSError:
                pass
        finally:
            if work.exists() and final.is_dir() and (final / f"{spec.name}.net.xml").is_file():
                shutil.rmtree(work, ignore_errors=True)
    built = BuiltNetwork(spec, net_file, route_file)
    _BUILT[key] = built
    return built


def read_lane_shapes(net_file: Path) -> dict[str, np.ndarray]:
    """Lane id → its shape (k × 2 points) from a built ``.net.xml``, internal lanes included."""
    shapes = {}
    for lane in ET.parse(net_file).getroot().iter("lane"):
        pts = [tuple(float(v) for v in p.split(",")[:2]) for p in lane.get("shape", "").split()]
        if pts:
            shapes[lane.get("id")] = np.array(pts)
    return shapes


# --- the 2×2 traffic-light grid (docs/specification.md §5.5) ---------------------------

GRID_ROWS, GRID_COLS = 2, 2
GRID_INNER, GRID_ENTRY, GRID_EXIT = 300.0, 300.0, 100.0
GRID_SPEED = 35.0
GRID_INFLOW = 300  # veh/h on each entry edge: the first version's demand (issue 23), still an option

#: FLOW's SumoCarFollowingParams defaults, which both FLOW benchmarks keep (apart from maxSpeed)
FLOW_VEHICLE = ('accel="2.6" decel="7.5" sigma="0.5" tau="1" minGap="2.5" length="5" speedFactor="1" '
                'speedDev="0.1" impatience="0.5"')


def _xml(root: str, items: list[str]) -> str:
    return f"<{root}>\n" + "".join(f"    {it}\n" for it in items) + f"</{root}>\n"


def grid_network(rows: int = GRID_ROWS, cols: int = GRID_COLS, inflow: float = GRID_INFLOW,
                 inner: float = GRID_INNER, entry: float = GRID_ENTRY, exit: float = GRID_EXIT,
                 speed: float = GRID_SPEED, side_inflow: float | None = None,
                 departures: str = "regular") -> NetworkSpec:
    """FLOW's traffic-light grid with straight-through routes only.

    ``inflow`` is the demand (veh/h) on each entry edge of the horizontal roads (``e``, ``w``),
    ``side_inflow`` that of the vertical ones (``n``, ``s``; ``None``: the same as ``inflow``).
    ``departures``: ``"regular"`` (SUMO's ``vehsPerHour``: evenly spaced, the same every
    seed) or ``"random"`` (SUMO's ``probability``: a departure each second with probability
    rate / 3600, drawn from the simulation's seed, i.e. Bernoulli arrivals ≈ Poisson).

    Intersection ``J{r*cols+c}`` sits at row ``r`` (from the bottom), column ``c``. Each road is
    one-way with one lane; northbound roads ``n{c}_{k}``, southbound ``s{c}_{k}``, eastbound
    ``e{r}_{k}``, westbound ``w{r}_{k}``, ``k`` counting the road's segments in its direction of
    travel (0 the entry edge, ``rows``/``cols`` the exit edge). ``meta['incoming']`` lists, per
    intersection, its incoming edges from the bottom, right, top and left.
    """
    xs = [entry + c * inner for c in range(cols)]
    ys = [entry + r * inner for r in range(rows)]
    nodes = [f'<node id="J{r * cols + c}" x="{xs[c]:.2f}" y="{ys[r]:.2f}" type="traffic_light" tlType="static"/>'
             for r in range(rows) for c in range(cols)]
    edges, routes, flows = [], [], []
    incoming: dict[str, list[str]] = {f"J{i}": [""] * 4 for i in range(rows * cols)}  # bottom, right, top, left
    lengths: dict[str, float] = {}

    if departures not in ("regular", "random"):
        raise SpaceRLError(f"departures must be 'regular' or 'random', got {departures!r}")
    side_inflow = inflow if side_inflow is None else side_inflow
    for name, rate in (("inflow", inflow), ("side_inflow", side_inflow)):
        if not 0 < float(rate) <= 3600:
            raise SpaceRLError(f"{name} must be in (0, 3600] veh/h per entry edge, got {rate}")

    def demand(rate: float) -> str:
        if departures == "random":
            return f'probability="{float(rate) / 3600:.6g}"'
        return f'vehsPerHour="{float(rate):g}"'

    def road(prefix: str, points: list[tuple[float, float]], junctions: list[str], sides: list[int]):
        # points: entry node, the junctions..., exit node; lengths entry, inner..., exit
        names = [f"{prefix}_{k}" for k in range(len(points) - 1)]
        ids = [f"{prefix}_in"] + junctions + [f"{prefix}_out"]
        nodes.append(f'<node id="{ids[0]}" x="{points[0][0]:.2f}" y="{points[0][1]:.2f}" type="priority"/>')
        nodes.append(f'<node id="{ids[-1]}" x="{points[-1][0]:.2f}" y="{points[-1][1]:.2f}" type="priority"/>')
        for k, name in enumerate(names):
            length = entry if k == 0 else (exit if k == len(names) - 1 else inner)
            lengths[name] = length
            edges.append(f'<edge id="{name}" from="{ids[k]}" to="{ids[k + 1]}" numLanes="1" speed="{speed:g}" '
                         f'length="{length:g}" priority="1"/>')
            if k < len(junctions):
                incoming[junctions[k]][sides[k]] = name
        routes.append(f'<route id="r_{prefix}" edges="{" ".join(names)}"/>')
        rate = inflow if prefix[0] in "ew" else side_inflow
        flows.append(f'<flow id="{prefix}" type="human" route="r_{prefix}" begin="0" end="86400" '
                     f'{demand(rate)} departSpeed="30" departLane="free"/>')
        return names

    connections = []
    for c in range(cols):
        x = xs[c]
        up = [f"J{r * cols + c}" for r in range(rows)]
        names = road(f"n{c}", [(x, ys[0] - entry)] + [(x, y) for y in ys] + [(x, ys[-1] + exit)], up, [0] * rows)
        connections += [f'<connection from="{a}" to="{b}" fromLane="0" toLane="0"/>' for a, b in zip(names, names[1:])]
        names = road(f"s{c}", [(x, ys[-1] + entry)] + [(x, y) for y in reversed(ys)] + [(x, ys[0] - exit)],
                     up[::-1], [2] * rows)
        connections += [f'<connection from="{a}" to="{b}" fromLane="0" toLane="0"/>' for a, b in zip(names, names[1:])]
    for r in range(rows):
        y = ys[r]
        right = [f"J{r * cols + c}" for c in range(cols)]
        names = road(f"e{r}", [(xs[0] - entry, y)] + [(x, y) for x in xs] + [(xs[-1] + exit, y)], right, [3] * cols)
        connections += [f'<connection from="{a}" to="{b}" fromLane="0" toLane="0"/>' for a, b in zip(names, names[1:])]
        names = road(f"w{r}", [(xs[-1] + entry, y)] + [(x, y) for x in reversed(xs)] + [(xs[0] - exit, y)],
                     right[::-1], [1] * cols)
        connections += [f'<connection from="{a}" to="{b}" fromLane="0" toLane="0"/>' for a, b in zip(names, names[1:])]

    vtype = f'<vType id="human" carFollowModel="IDM" maxSpeed="30" {FLOW_VEHICLE}/>'
    route_xml = _xml("routes", [vtype, *routes, *flows])
    meta = {"junctions": sorted(incoming), "incoming": incoming, "edges": sorted(lengths), "lengths": lengths,
            "max_speed": float(speed), "max_length": float(max(inner, entry, exit)), "vehicle_length": 5.0}
    return NetworkSpec("grid", _xml("nodes", nodes), _xml("edges", edges), _xml("connections", connections),
                       route_xml, options=("--no-turnarounds", "true", "--tls.default-type", "static"), meta=meta)


# --- the bottleneck (docs/specification.md §5.6) ---------------------------------------

BOTTLENECK_LENGTHS = (100.0, 310.0, 140.0, 280.0, 155.0)
BOTTLENECK_LANES = (4, 4, 4, 2, 1)
BOTTLENECK_SPEED = 23.0


CAR_FOLLOWING = {"idm": "IDM", "krauss": "Krauss"}


def bottleneck_network(inflow: float = 2500.0, av_fraction: float = 0.10, scaling: int = 1,
                       car_following: str = "krauss") -> NetworkSpec:
    """FLOW's bottleneck: edges ``1``–``5`` (100/310/140/280/155 m, 4/4/4/2/1 lanes × ``scaling``,
    23 m/s) with zipper merges where 4 lanes become 2 and 2 become 1 (lane i feeds lane ⌊i/2⌋);
    humans (type ``human``) and autonomous vehicles (type ``av``, ids ``av.N``) enter on edge 1.
    ``car_following``: both types' car-following model, ``"idm"`` (FLOW's default) or
    ``"krauss"`` (SUMO's default, the first version here)."""
    model = CAR_FOLLOWING.get(str(car_following).lower())
    if model is None:
        raise SpaceRLError(f"car_following must be one of {', '.join(CAR_FOLLOWING)}, got {car_following!r}")
    if not 0 < float(inflow) <= 10_000:
        raise SpaceRLError(f"inflow must be in (0, 10000] veh/h, got {inflow}")
    if not 0 <= float(av_fraction) <= 1:
        raise SpaceRLError(f"av_fraction must be in [0, 1], got {av_fraction}")
    lanes = [n * scaling for n in BOTTLENECK_LANES]
    xs = np.concatenate([[0.0], np.cumsum(BOTTLENECK_LENGTHS)])
    kinds = ["priority", "priority", "priority", "zipper", "zipper", "priority"]
    nodes = [f'<node id="n{k}" x="{x:.2f}" y="0.00" type="{t}"/>' for k, (x, t) in enumerate(zip(xs, kinds))]
    edges = [f'<edge id="{k + 1}" from="n{k}" to="n{k + 1}" numLanes="{n}" speed="{BOTTLENECK_SPEED:g}" '
             f'length="{length:g}"/>' for k, (n, length) in enumerate(zip(lanes, BOTTLENECK_LENGTHS))]
    connections = []
    for k in range(4):
        for i in range(lanes[k]):
            j = i if lanes[k + 1] == lanes[k] else i // 2
            connections.append(f'<connection from="{k + 1}" to="{k + 2}" fromLane="{i}" toLane="{j}"/>')
    cf = "" if model == "Krauss" else f'carFollowModel="{model}" '  # the first version's XML unchanged
    types = [f'<vType id="human" {cf}maxSpeed="30" {FLOW_VEHICLE}/>',
             f'<vType id="av" {cf}maxSpeed="{BOTTLENECK_SPEED:g}" {FLOW_VEHICLE} color="1,0,0"/>']
    flows = [f'<flow id="human" type="human" route="main" begin="0" end="86400" '
             f'vehsPerHour="{inflow * (1 - av_fraction):g}" departSpeed="10" departLane="random"/>',
             f'<flow id="av" type="av" route="main" begin="0" end="86400" '
             f'vehsPerHour="{inflow * av_fraction:g}" departSpeed="10" departLane="random"/>']
    route_xml = _xml("routes", [*types, '<route id="main" edges="1 2 3 4 5"/>', *flows])
    meta = {"edges": [str(k + 1) for k in range(5)], "lanes": dict(zip("12345", lanes)),
            "lengths": dict(zip("12345", BOTTLENECK_LENGTHS)), "max_speed": BOTTLENECK_SPEED}
    return NetworkSpec("bottleneck", _xml("nodes", nodes), _xml("edges", edges), _xml("connections", connections),
                       route_xml, options=("--no-turnarounds", "true"), meta=meta)
