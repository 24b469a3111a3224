"""The offline check of the built book flags network resources and accepts local ones."""
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("check_offline_html", ROOT / "tools" / "check_offline_html.py")
check = importlib.util.module_from_spec(spec)
spec.loader.exec_module(check)


def _site(tmp_path, body):
    (tmp_path / "index.html").write_text("<html><head></head><body>ok</body></html>")
    (tmp_path / "page.html").write_text(f"<html><head>{body}</head><body></body></html>")
    return tmp_path


def test_flags_cdn_stylesheet_and_script(tmp_path):
    site = _site(tmp_path, '<link rel="stylesheet" href="https://cdn.example/x.css">'
                           '<script src="//cdn.example/y.js"></script>')
    problems = check.external_resources(site)
    assert len(problems) == 2 and "x.css" in problems[0] and "y.js" in problems[1]


def test_accepts_local_and_data_resources_and_plain_links(tmp_path):
    site = _site(tmp_path, '<link rel="stylesheet" href="_static/a.css"><script src="_static/mathjax/tex-mml-chtml.js">'
                           '</script><img src="data:image/png;base64,AAAA"><a href="https://doi.org/x">paper</a>'
                           '<link rel="canonical" href="https://example.org/">')
    assert check.external_resources(site) == []


def test_missing_build_is_an_error(tmp_path):
    assert check.main([str(tmp_path)]) == 1
