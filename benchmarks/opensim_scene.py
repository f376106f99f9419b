"""The hanging-mass scene of benchmarks/coupled.py in OpenSim, with Millard2012EquilibriumMuscle.

n identical copies side by side: a 20 kg body on a vertical slider, hanging from the ground by
one Millard2012EquilibriumMuscle (compliant tendon) with the numbers of myotendon's
hanging_mass model (Geyer & Herr 2010's GAS: F_max 1500 N, l_opt 0.05 m, l_slack 0.40 m,
v_max 12 l_opt/s, no pennation; activation and deactivation time constants 0.01 s), path
length 0.45 m at the start, constant excitation 0.3 from t = 0, default activation 0.3 and the
muscles equilibrated (OpenSim's equilibrateMuscles), as the myotendon run starts in static
equilibrium. OpenSim's own curves and defaults otherwise (fibre damping 0.1, minimum activation
0.01): the muscle models differ, so only costs and each engine's accuracy against its own tight
reference are compared, never the trajectories against each other.

Run as a script (in its own process, so OpenSim's libraries never meet MuJoCo's and Numba's):

    python benchmarks/opensim_scene.py --n 10 --integrator euler --duration 1 --dt 0.001

prints one JSON object: wall and CPU time (of the integrating thread) [s], simulated time [s], and with ``--sample DT`` the slider
coordinates of copy 0 at the sample times. Integrators: ``euler`` (explicit Euler, fixed step
``--dt``), ``default`` (OpenSim's default, Runge-Kutta-Merson with accuracy 1e-5, adaptive),
``reference`` (Runge-Kutta-Merson at accuracy 1e-10), or any of :data:`INTEGRATORS` with
``--accuracy``. ``--excitation square``: 0.8 and 0.05 alternating every 0.25 s from 0.8
(a 2 Hz square wave; the muscles start equilibrated at 0.8), as an OpenSim
``PiecewiseConstantFunction``. Requires ``pip install opensim``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

F_MAX, L_OPT, L_SLACK, V_MAX = 1500.0, 0.05, 0.40, 12.0
MASS, U = 20.0, 0.3
SQUARE = (0.8, 0.05, 0.25)
"""The square-wave excitation: ``0.8`` on ``[0, 0.25)``, ``0.05`` on ``[0.25, 0.5)``, ... (2 Hz)."""

INTEGRATORS = {
    "euler": "ExplicitEuler", "rk2": "RungeKutta2", "rk3": "RungeKutta3",
    "rkfeldberg": "RungeKuttaFeldberg", "rkmerson": "RungeKuttaMerson",
    "semiexpliciteuler2": "SemiExplicitEuler2", "verlet": "Verlet", "cpodes": "CPodes",
}
"""``--integrator`` names -> OpenSim's ``Manager.IntegratorMethod`` (error-controlled ones take
``--accuracy``; ``default`` is Runge-Kutta-Merson at 1e-5, ``reference`` at 1e-10)."""


def square_function(duration: float):
    import opensim as osim

    high, low, half = SQUARE
    f = osim.PiecewiseConstantFunction()
    k = 0
    while k * half <= duration + half:
        f.addPoint(k * half, high if k % 2 == 0 else low)
        k += 1
    return f


def build(n: int, excitation: str = "constant", duration: float = 1.0):
    import opensim as osim

    model = osim.Model()
    model.setName(f"hanging_masses_{n}")
    model.setGravity(osim.Vec3(0.0, -9.81, 0.0))
    # a slider moves along its frames' x axis: both frames turned +90 deg about z put x up
    turn = osim.Vec3(0.0, 0.0, math.pi / 2)
    controller = osim.PrescribedController()
    coords, muscles = [], []
    for i in range(n):
        x = 0.3 * i
        body = osim.Body(f"mass{i}", MASS, osim.Vec3(0.0), osim.Inertia(0.02, 0.02, 0.02))
        model.addBody(body)
        joint = osim.SliderJoint(f"lift{i}", model.getGround(), osim.Vec3(x, 0.5, 0.0), turn,
                                 body, osim.Vec3(0.0), turn)
        coord = joint.updCoordinate()
        coord.setName(f"lift{i}")
        coord.setDefaultValue(0.0)
        model.addJoint(joint)
        muscle = osim.Millard2012EquilibriumMuscle(f"lifter{i}", F_MAX, L_OPT, L_SLACK, 0.0)
        muscle.setMaxContractionVelocity(V_MAX)
        muscle.setActivationTimeConstant(0.01)
        muscle.setDeactivationTimeConstant(0.01)
        muscle.setDefaultActivation(U if excitation == "constant" else SQUARE[0])
        muscle.addNewPathPoint(f"origin{i}", model.getGround(), osim.Vec3(x, 1.0, 0.0))
        muscle.addNewPathPoint(f"insertion{i}", body, osim.Vec3(0.0, 0.05, 0.0))
        model.addForce(muscle)
        controller.addActuator(muscle)
        controller.prescribeControlForActuator(
            f"lifter{i}", osim.Constant(U) if excitation == "constant"
            else square_function(duration))
        coords.append(f"lift{i}")
        muscles.append(f"lifter{i}")
    model.addController(controller)
    return model


def _integrate_once(osim, model, integrator, duration, dt, sample, accuracy):
    """One run from the equilibrated start: (wall and CPU time of the integration [s], times,
    slider positions of copy 0, initial tendon force [N])."""
    state = model.initSystem()
    model.equilibrateMuscles(state)
    coord = model.getCoordinateSet().get("lift0")
    muscle = model.getMuscles().get("lifter0")
    model.realizeDynamics(state)
    f0 = muscle.getTendonForce(state)
    manager = osim.Manager(model)
    manager.setRecordStatesTrajectory(False)
    if integrator == "euler":
        manager.setIntegratorMethod(osim.Manager.IntegratorMethod_ExplicitEuler)
        manager.setIntegratorFixedStepSize(dt)
    elif integrator == "reference":
        manager.setIntegratorMethod(osim.Manager.IntegratorMethod_RungeKuttaMerson)
        manager.setIntegratorAccuracy(1e-10)
    elif integrator in INTEGRATORS:
        manager.setIntegratorMethod(getattr(osim.Manager,
                                            f"IntegratorMethod_{INTEGRATORS[integrator]}"))
        if accuracy is not None:
            manager.setIntegratorAccuracy(accuracy)
    elif integrator != "default":
        raise SystemExit(f"--integrator must be default, reference or one of "
                         f"{sorted(INTEGRATORS)}, got {integrator!r}")
    state.setTime(0.0)
    manager.initialize(state)
    times = [0.0]
    q = [coord.getValue(state)]
    t0 = time.perf_counter()
    c0 = time.thread_time()
    if sample:
        k = 1
        while k * sample <= duration * (1 + 1e-12):
            s = manager.integrate(k * sample)
            times.append(k * sample)
            q.append(coord.getValue(s))
            k += 1
    else:
        s = manager.integrate(duration)
        times.append(duration)
        q.append(coord.getValue(s))
    cpu = time.thread_time() - c0
    wall = time.perf_counter() - t0
    return wall, cpu, times, q, f0


def run(n: int, integrator: str, duration: float, dt: float, sample: float | None,
        excitation: str = "constant", accuracy: float | None = None, repeats: int = 1,
        max_wall: float = 20.0) -> dict:
    import opensim as osim

    osim.Logger.setLevelString("error")  # equilibrateMuscles logs to stdout otherwise
    osim.Logger.removeFileSink()  # and to ./opensim.log
    model = build(n, excitation, duration)
    walls, cpus = [], []
    while True:
        wall, cpu, times, q, f0 = _integrate_once(osim, model, integrator, duration, dt,
                                                  sample, accuracy)
        walls.append(wall)
        cpus.append(cpu)
        if len(walls) >= repeats or sum(walls) > max_wall:
            break
    wall = min(walls)
    cpu = min(cpus)
    # (the Python binding does not expose the step count; with the states trajectory recorded,
    # explicit Euler was checked to take exactly one 1 ms step per ms of simulated time)
    return {"n": n, "integrator": integrator, "dt": dt if integrator == "euler" else None,
            "duration": duration, "wall_s": wall, "wall_per_sim_s": wall / duration,
            "cpu_s": cpu, "cpu_per_sim_s": cpu / duration,
            "initial_tendon_force_N": f0, "t": times, "q": q, "excitation": excitation,
            "accuracy": accuracy, "repeats_wall_s": walls, "repeats_cpu_s": cpus,
            "opensim": osim.GetVersionAndDate()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1)
    parser.add_argument("--integrator", default="euler")
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--dt", type=float, default=0.001)
    parser.add_argument("--sample", type=float, default=None)
    parser.add_argument("--excitation", choices=("constant", "square"), default="constant")
    parser.add_argument("--accuracy", type=float, default=None)
    parser.add_argument("--repeats", type=int, default=1,
                        help="integrate this many times (while the total stays under "
                             "--max-wall seconds) and report the fastest")
    parser.add_argument("--max-wall", type=float, default=20.0)
    args = parser.parse_args(argv)
    try:
        import opensim  # noqa: F401
    except (ImportError, OSError) as e:  # the exact failure is the evidence for a blocked note
        print(json.dumps({"error": f"{type(e).__name__}: {e}"}))
        return 3
    print(json.dumps(run(args.n, args.integrator, args.duration, args.dt, args.sample,
                          args.excitation, args.accuracy, args.repeats, args.max_wall)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
