"""The documentation: the pages made from the code are current, every task's observation keys
are documented with a unit, the README's links resolve, and the site builds with warnings as
errors (broken links, missing pages, unresolved API references)."""

import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from mjland import tasks
from mjland.envs.gymnasium_env import gym_id
from mjland.train import envs, release

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("generate", ROOT / "docs" / "generate.py")
generate = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(generate)


def test_the_generated_pages_are_current():
    assert generate.stale() == [], "run python docs/generate.py"


def test_a_page_that_drifts_from_the_code_is_found(tmp_path):
    for path, text in generate.pages().items():
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / path).write_text(text)
    assert generate.stale(tmp_path) == []
    page = tmp_path / "tasks" / "rocket.md"
    page.write_text(page.read_text().replace("`pad_speed`", "`pad_velocity`"))
    assert generate.stale(tmp_path) == [Path("tasks/rocket.md")]


@pytest.mark.parametrize("domain", sorted(tasks.DOMAINS))
def test_a_task_page_gives_its_domains_kwargs_tasks_and_conditions(domain):
    page = (ROOT / "docs" / "tasks" / f"{domain}.md").read_text()
    assert tasks.kwarg_table(domain) in page
    for name in tasks.DOMAINS[domain].variants:
        assert f"`{domain}/{name}`" in page
    for condition in tasks.DOMAINS[domain].conditions:
        assert f"`{condition}`" in page


@pytest.mark.parametrize(("domain", "name"), tasks.ALL_TASKS, ids=lambda v: str(v))
def test_every_observation_key_is_documented_with_a_unit(domain, name):
    units = tasks.observation_units(domain)
    env = tasks.load(domain, name, {"random": 0})
    try:
        keys = list(env.observation_spec())
    finally:
        env.close()
    assert [key for key in keys if not units.get(key)] == []


@pytest.mark.parametrize(("domain", "name"), tasks.ALL_TASKS, ids=lambda v: str(v))
def test_a_task_declares_images_exactly_when_its_observations_hold_some(domain, name):
    env = tasks.load(domain, name, {"random": 0})
    try:
        images = any(envs.is_image(spec) for spec in env.observation_spec().values())
    finally:
        env.close()
    assert tasks.variant(domain, name).images == images
    assert (f"{domain}/{name}" in tasks.vector_tasks()) == (not images)


def test_the_nav_lists_every_reference_page():
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text())
    section = next(entry["API reference"] for entry in config["nav"] if "API reference" in entry)
    assert section == [f"reference/{module}.md" for module in generate.REFERENCE]


def test_the_readmes_links_resolve():
    readme = (ROOT / "README.md").read_text()
    links = re.findall(r"\]\(([^)#\s]+)\)", readme)
    assert links
    missing = [link for link in links if "://" not in link and not (ROOT / link).exists()]
    assert missing == []


def test_the_site_builds_with_warnings_as_errors(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet"]
        + ["--site-dir", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
        check=False,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "site" / "tasks" / "rocket" / "index.html").is_file()
    api = (tmp_path / "site" / "reference" / "mjland.policies.export" / "index.html").read_text()
    assert "ExportedPolicy" in api


def _section(text, heading):
    return text.split(f"\n{heading}\n", 1)[1].split("\n## ", 1)[0]


def test_the_readmes_task_table_names_every_task_with_its_id_and_baseline():
    """The README keeps a short task table of its own; it must agree with the registry."""
    rows = {
        cells[1].strip("`"): cells
        for line in _section((ROOT / "README.md").read_text(), "## Tasks").splitlines()
        if line.startswith("| `") and len(cells := [c.strip() for c in line.split("|")]) > 4
    }
    for domain, name in tasks.ALL_TASKS:
        cells = rows[f"{domain}/{name}"]
        assert cells[2] == f"`{gym_id(domain, name)}`"
        assert cells[4].startswith(f"`{tasks.variant(domain, name).baseline.name}`")


def test_the_readmes_pretrained_rows_agree_with_the_shipped_cards():
    rows = [
        [c.strip() for c in line.split("|")[1:-1]]
        for line in _section(
            (ROOT / "README.md").read_text(), "## Pretrained policies"
        ).splitlines()
        if line.startswith("| `")
    ]
    checked = 0
    for path in sorted(release.PRETRAINED.glob("*.json")):
        card = json.loads(path.read_text())
        variant = f" (`pretrained:{card['variant']}`)" if card.get("variant") else ""
        policy = card["evaluation"]["policy"]
        low, high = policy["success_ci95"]
        row = next(r for r in rows if r[0] == f"`{card['task']}`{variant}")
        assert row[1] == f"`{card['recipe']}`"
        assert row[2] == card["algorithm"]
        assert row[3] == ("yes" if card["demonstrations"] else "no")
        assert row[4] == f"{policy['success_rate']:.0%} ({low:.0%}-{high:.0%})"
        checked += 1
    assert checked == len(list(release.PRETRAINED.glob("*.json")))
