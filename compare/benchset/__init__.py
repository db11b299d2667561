"""The benchmark set ``uavfog-bench/1`` (docs/bench.md): fixed instances with proven bounds.

- ``instances``: the families and their recipes (how each instance's scenario is rebuilt);
- ``answers``: the value and feasibility of any answer (a decision, a path, a stop and a
  decision), re-evaluated by the model: the one place ``run``, ``score`` and ``verify`` judge;
- ``certify``: the certificate of one instance (best-known answer, dual bound and its data);
- ``release``: reading and writing the released set file;
- ``verify``: recomputing every certificate from its stored data;
- ``board``: per-instance rows, the leaderboard and the performance profile;
- ``runner``: solving every instance with a registered method, resumable through the store;
- ``export``: the set as plain JSON files for tools outside uavfog.
"""

#: The version of the set: fixed forever once released; a changed instance is a new version.
VERSION = "uavfog-bench/1"
#: An instance is ``solved`` when its certified relative gap is at most this and the
#: proving procedure reported optimality (docs/bench.md "Certificates").
SOLVED_GAP = 1e-4
