"""The compiled-code cache: one library per expression, built once when several processes ask at once."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from biped_ocp.pipeline.compiled import compiler

SCRIPT = textwrap.dedent('''
    import casadi as ca
    from biped_ocp.pipeline.compiled import dae_function
    x, t, p = ca.SX.sym("x", 3), ca.SX.sym("t"), ca.SX.sym("p")
    f = dae_function(t, x, p, ca.sin(x) * p + 1.2345 * t, name="locktest")
    out = f(t=0.5, x=[0.1, 0.2, 0.3], p=2.0)
    print(f.class_name(), float(out["ode"][0]))
''')


@pytest.mark.skipif(compiler() is None, reason="no C compiler")
def test_parallel_processes_compile_once(tmp_path):
    env = dict(os.environ, BIPED_OCP_CACHE=str(tmp_path), BIPED_OCP_NO_COMPILE="")
    procs = [subprocess.Popen([sys.executable, "-c", SCRIPT], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(3)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-500:] for o in outs]
    values = {o[0].split()[-1] for o in outs}
    assert len(values) == 1, values  # the same function everywhere
    libs = sorted(f.name for f in tmp_path.iterdir() if f.suffix == ".so")
    leftovers = [f.name for f in tmp_path.iterdir() if f.suffix == ".tmp"]
    assert len(libs) == 1 and not leftovers, (libs, leftovers)
    assert all("External" in o[0] or "external" in o[0].lower() for o in outs), outs
