"""Optimal control of the elastic biped: direct collocation on the plant's implicit residual.

Modules
-------
transcription
    Radau IIA (any degree) and Hermite-Simpson as objects; ``Function.map`` over the points.
nlp
    A scaled NLP of named blocks, named constraint / bound groups and named cost terms; IPOPT
    (MUMPS, exact Hessian); :class:`SolveResult` with status, violated groups, multipliers.
reduced
    The plant on the base and one leg, mirrored, for synchronous hopping.
periodic
    The periodic hopping / tracking OCP of a problem's ``ocp`` section.
guess
    Initial guesses: a settled pipeline cycle; a solution on another mesh.
elastic
    One slack per group to name what makes a problem infeasible.
ratings
    The units' ratings as constraint groups (the limits of :mod:`biped_ocp.limits`).
resim
    Open-loop re-simulation of an optimum with the forward simulator.
judge
    The optimum's design verdict on its re-simulation (the same verdict as every verb's).
continuation
    The continuation's stages, step control and starts; the store of transcribed problems.
store
    Solved optima kept for neighbouring problems (one more start).
solution
    An optimum as full-robot trajectories and metrics.
outcome
    Typed results: stages, starts, metrics, timing, metadata, the outcome, the mesh check.
run
    :func:`solve_ocp`: guess, continuation, final solve, diagnosis, re-simulation.
"""
