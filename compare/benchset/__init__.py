"""The benchmark set ``uavfog-bench`` (docs/bench.md): fixed instances with proven bounds,
in versions (``uavfog-bench/1``, released; ``uavfog-bench/2``, in preparation).

- ``instances``: the families of each version and their recipes (how each instance's
  scenario is rebuilt);
- ``kinds``: the table of the kinds of instance (``assignment``, ``path``, ``mission``,
  ``horizon``, ``fleet-assignment``, ``fleet-mission``): per kind its fields, its judge, its certificate, its deep re-proof, its
  export and its ``bench run`` call, the one place a kind is defined;
- ``fields``: the checks of a set file's fields;
- ``answers``: the judges of a decision, a path, a stop and a decision, re-evaluated by
  the model (``kinds.judge``: the one place ``run``, ``score`` and ``verify`` judge);
- ``certify``: the certificates of the assignment (and fleet-assignment), path and mission
  (and fleet-mission) kinds;
- ``horizon``: the ``horizon`` kind (a stream of batches and its trajectory);
- ``release``: the versions, reading and writing set files;
- ``verify``: recomputing every certificate from its stored data;
- ``board``: per-instance rows, the leaderboard and the performance profile;
- ``runner``: solving every instance with a registered method, resumable through the store;
- ``export``: the set as plain JSON files for tools outside uavfog.
"""

#: The versions of the set: each fixed forever once released; a changed or added instance
#: is a new version.
VERSION_1 = "uavfog-bench/1"
VERSION_2 = "uavfog-bench/2"
#: Every version shipped, oldest first (``release.VERSIONS`` holds their files and digests).
VERSION_NAMES = (VERSION_1, VERSION_2)
#: The set the commands read without ``--set``: the latest released version.
DEFAULT_SET = VERSION_1
#: An instance is ``solved`` when its certified relative gap is at most this and the
#: proving procedure reported optimality (docs/bench.md "Certificates").
SOLVED_GAP = 1e-4
