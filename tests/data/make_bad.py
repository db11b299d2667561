"""Regenerate the malformed-scenario corpus in ``tests/data/bad/``.

Each file is a valid ``small`` scenario with one defect. Its name is
``<field>--<defect>.json``; the loader must reject it with exit code 2 and a message that
names ``<field>``. Run: ``python tests/data/make_bad.py``.
"""

import copy
import json
from pathlib import Path

from formulations.core import scenario as sc

HERE = Path(__file__).parent / "bad"


def base() -> dict:
    scen = sc.generate(sc.preset_params("small"), 7, preset="small")
    return json.loads(sc.dumps(scen))


def defects(b: dict) -> dict:
    """name -> mutated copy of the valid object ``b`` (or raw text)."""
    first_block = b["obstacles"][0]
    centre_of_block = [(first_block[0] + 0.5) * 100.0, (first_block[1] + 0.5) * 100.0]

    def mut(fn):
        o = copy.deepcopy(b)
        fn(o)
        return o

    return {
        "format--wrong-version": mut(lambda o: o.update(format="uavfog-scenario/0")),
        "format--missing": mut(lambda o: o.pop("format")),
        "seed--string": mut(lambda o: o.update(seed="seven")),
        "params--not-object": mut(lambda o: o.update(params=[1, 2])),
        "params.K--missing": mut(lambda o: o["params"].pop("K")),
        "params.K--float": mut(lambda o: o["params"].update(K=3.5)),
        "params.G--zero": mut(lambda o: o["params"].update(G=0)),
        "params.B--negative": mut(lambda o: o["params"].update(B=-1e6)),
        "params.N_c--string": mut(lambda o: o["params"].update(N_c="40")),
        "params.p_md_min--above-max": mut(lambda o: o["params"].update(p_md_min=0.1)),
        "params.link_model--unknown": mut(lambda o: o["params"].update(link_model="fading")),
        "params.colour--unknown-key": mut(lambda o: o["params"].update(colour="red")),
        "params.eps--bool": mut(lambda o: o["params"].update(eps=True)),
        "obstacles[0]--outside-grid": mut(lambda o: o["obstacles"].__setitem__(0, [20, 3])),
        "obstacles[1]--not-pair": mut(lambda o: o["obstacles"].__setitem__(1, [1, 2, 3])),
        "obstacles--duplicate": mut(lambda o: o["obstacles"].append(list(o["obstacles"][0]))),
        "mds--count-mismatch": mut(lambda o: o["mds"].pop()),
        "mds[0]--in-obstacle": mut(lambda o: o["mds"].__setitem__(0, centre_of_block)),
        "mds[1]--outside-area": mut(lambda o: o["mds"].__setitem__(1, [2500.0, 10.0])),
        "uav_start--in-obstacle": mut(lambda o: o.update(uav_start=centre_of_block)),
        "uav_start--missing": mut(lambda o: o.pop("uav_start")),
        "tasks[0].md--no-such-md": mut(lambda o: o["tasks"][0].update(md=9)),
        "tasks[0].s--negative": mut(lambda o: o["tasks"][0].update(s=-5.0)),
        "tasks[0].c--missing": mut(lambda o: o["tasks"][0].pop("c")),
        "tasks[1]--not-object": mut(lambda o: o["tasks"].__setitem__(1, 42)),
        "tasks--not-list": mut(lambda o: o.update(tasks={"md": 0})),
        "top level--not-object": [1, 2, 3],
        "JSON--truncated": sc.dumps(sc.from_json_dict(b))[:200],
        "params.R_comm--nan": sc.dumps(sc.from_json_dict(b)).replace('"R_comm":3000.0', '"R_comm":NaN'),
    }


def main() -> None:
    HERE.mkdir(exist_ok=True)
    for old in HERE.glob("*.json"):
        old.unlink()
    for name, obj in defects(base()).items():
        text = obj if isinstance(obj, str) else json.dumps(obj)
        (HERE / f"{name}.json").write_text(text)


if __name__ == "__main__":
    main()
