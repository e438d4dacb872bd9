"""The graph page's compiled-template cache is private to the process.

Compiled jinja2 templates are code the app runs. A folder that someone else prepared in the shared
temp dir must never be read: here an attacker plants a compiled "template" whose code writes a
marker file, in a fixed shared folder (hrc-app-jinja-cache) of the temp dir, and the app draws a
graph page in a fresh process.
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

PLANT = r'''
import sys
from pathlib import Path
from jinja2 import Environment, FileSystemBytecodeCache, FileSystemLoader
import pyvis.network as pn
from pyvis.network import Network

tmp, marker = Path(sys.argv[1]), sys.argv[2]
net = Network(cdn_resources="in_line")
folder = list(net.templateEnv.loader.searchpath)
env = Environment(loader=FileSystemLoader(folder))
planted = tmp / "hrc-app-jinja-cache"
planted.mkdir(mode=0o777)
cache = FileSystemBytecodeCache(str(planted))
name = net.path
source, filename, _ = env.loader.get_source(env, name)
bucket = cache.get_bucket(env, name, filename, source)
bucket.code = compile(f"open({marker!r}, 'w').write('pwned')", "<planted>", "exec")
cache.set_bucket(bucket)
print(len(list(planted.iterdir())))
'''

DRAW = r'''
import os, stat, sys
from tests.run_fixtures import iron_chain_graph
from app.views import graph_view as G
from hrc.graphs import discoverable_parents
g = iron_chain_graph()
html = G.graph_to_html(G.overlay_view(g, discoverable_parents(g), [("A", "wood")]))
html2 = G.graph_to_html(G.overlay_view(g, discoverable_parents(g), []))
d = G.jinja_cache_dir()
st = os.stat(d)
print(d, oct(stat.S_IMODE(st.st_mode)), st.st_uid == os.getuid(), "vis.DataSet" in html and "vis.DataSet" in html2)
'''


def _env(tmp_path):
    env = dict(os.environ, TMPDIR=str(tmp_path), PYTHONPATH=os.pathsep.join([str(ROOT), str(ROOT / "tests")]))
    return env


def test_a_planted_template_cache_is_never_run(tmp_path):
    marker = tmp_path / "marker"
    out = subprocess.run([sys.executable, "-c", PLANT, str(tmp_path), str(marker)], capture_output=True,
                         text=True, env=_env(tmp_path), timeout=60)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.strip()) == 1  # the payload really is in place, where a fixed shared cache would look
    # Sanity: the planted payload would run if a bytecode cache on that folder were used.
    drew = subprocess.run([sys.executable, "-c", DRAW], capture_output=True, text=True, env=_env(tmp_path),
                          cwd=ROOT, timeout=120)
    assert drew.returncode == 0, drew.stderr
    folder, mode, mine, ok = drew.stdout.split()
    assert not marker.exists(), "the app ran a compiled template it did not write"
    assert ok == "True"  # both pages drew
    assert Path(folder) != tmp_path / "hrc-app-jinja-cache"
    assert mode == "0o700" and mine == "True"  # private to this user
    # The private folder is removed when the process ends, so no stale code is left behind.
    assert not Path(folder).exists()


def test_the_private_folder_is_used_and_not_shared(tmp_path, monkeypatch):
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    from app.views import graph_view as G
    monkeypatch.setattr(G, "_JINJA_CACHE_DIR", None)
    a = G.jinja_cache_dir()
    assert a.parent == tmp_path and a.name.startswith("hrc-app-jinja-")
    assert stat.S_IMODE(os.stat(a).st_mode) == 0o700
    assert G.jinja_cache_dir() == a  # one folder per process
    monkeypatch.setattr(G, "_JINJA_CACHE_DIR", None)
    assert G.jinja_cache_dir() != a  # a new process would get a new, unguessable name
