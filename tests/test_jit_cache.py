"""Cached kernels are dropped when any module with compiled code changes (`tireroad.jit`):
numba checks a cached kernel against its own file only, so a kernel cached before a
callee in another module changed would run the old callee."""

from tireroad import jit


def package(tmp_path):
    root = tmp_path / "pkg"
    (root / "roads" / "__pycache__").mkdir(parents=True)
    (root / "contact" / "__pycache__").mkdir(parents=True)
    (root / "roads" / "profile.py").write_text("@jit.kernel\ndef f(x):\n    return x\n")
    (root / "contact" / "fused.py").write_text("@jit.kernel\ndef g(x):\n    return f(x)\n")
    (root / "cli.py").write_text("print('no compiled code here')\n")
    return root


def cached(root):
    for name in ("roads/__pycache__/profile.f-1.py311.nbi", "roads/__pycache__/profile.f-1.py311.1.nbc",
                 "contact/__pycache__/fused.g-1.py311.nbi"):
        (root / name).write_bytes(b"cache")
    return sorted(p.name for p in root.rglob("*.nb*"))


def test_a_changed_callee_drops_every_cached_kernel(tmp_path):
    root = package(tmp_path)
    jit.drop_stale_caches(root)                      # first stamp
    assert cached(root)
    assert jit.drop_stale_caches(root) == 0          # nothing changed: the caches stay
    assert len(list(root.rglob("*.nb*"))) == 3
    (root / "roads" / "profile.py").write_text("@jit.kernel\ndef f(x):\n    return 2 * x\n")
    assert jit.drop_stale_caches(root) == 3          # the caller's cache goes too
    assert not list(root.rglob("*.nb*"))


def test_modules_without_compiled_code_do_not_count(tmp_path):
    root = package(tmp_path)
    before = jit.source_stamp(root)
    (root / "cli.py").write_text("print('changed')\n")
    assert jit.source_stamp(root) == before
    (root / "contact" / "fused.py").write_text("@jit.kernel\ndef g(x):\n    return f(x) + 1\n")
    assert jit.source_stamp(root) != before
