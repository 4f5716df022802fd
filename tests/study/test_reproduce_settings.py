"""reproduce takes one settings object: built and checked at the command line, stored whole in results.json,
shown in the report."""

import json
from dataclasses import replace

import pytest

from handeye.semantics import parse_semantics
from handeye.study.reproduce import Beyond, ReproduceError, ReproduceSettings


def test_the_small_report_stores_the_settings_its_options_made(small_report):
    """The command's options land in results.json's ``settings``, each where it belongs, and the report shows them."""
    out, done = small_report
    assert done.returncode == 0, done.stderr
    settings = json.loads((out / "results.json").read_text())["settings"]
    assert settings["runs_scale"] == 0.5 and settings["scale_runs"] == 24 and settings["table2_trials"] == 10 and settings["seed"] == 0
    assert settings["problems"] == ["problem1", "problem2", "problem3"] and settings["semantics"] == "default"
    assert settings["beyond"]["trials"] == 5 and settings["beyond"]["programs"] == 2 and settings["beyond"]["online_seeds"] == 1
    assert settings["beyond"]["perturbation"]["episodes"] == 4
    page = (out / "report.html").read_text()
    assert "Settings of this run" in page and "<td>table2_trials</td><td style='text-align:left'>10</td>" in page


def test_settings_to_json_names_every_field_and_the_semantics_by_label():
    settings = ReproduceSettings(seed=7, runs_scale=2.0, scale_runs=50, problems=["problem2"], semantics=parse_semantics("termination=move"), table2_trials=3, beyond=None)
    data = settings.to_json()
    assert data == {"seed": 7, "runs_scale": 2.0, "scale_runs": 50, "problems": ["problem2"], "semantics": parse_semantics("termination=move").label(), "table2_trials": 3,
                    "beyond": None, "ablation_path": None, "workers": 2, "dask": None}
    assert settings.problems == ("problem2",)  # a list given is kept as a tuple: the settings are frozen whole
    with_beyond = replace(settings, beyond=Beyond(trials=4)).to_json()["beyond"]
    assert with_beyond["trials"] == 4 and with_beyond["robust_trials"] == 8 and with_beyond["perturbation"] == Beyond().perturbation.to_json()


@pytest.mark.parametrize("bad, match", [({"table2_trials": 0}, "table2_trials"), ({"problems": ()}, "problems")])
def test_bad_settings_are_refused_when_made(bad, match):
    with pytest.raises(ReproduceError, match=match):
        ReproduceSettings(**bad)
