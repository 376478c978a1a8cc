"""Hostile input: names that are paths, files that are not templates, inputs `render` cannot
read, bad flags, symbolic links and ``..`` under the output root. Each is one line naming the
key, flag or file, exit 2, and nothing written anywhere."""

import hashlib
import json
import os
import random
import struct

import pytest

from gearcad.cli import main
from gearcad.files import outputs
from gearcad.core.design import check_name
from gearcad.files.templates import load_design, read_toml
from gearcad.core.errors import DesignError


def tree(root):
    """Every path under ``root`` (hidden ones too) with a digest of each file."""
    out = {}
    for dirpath, dirs, files in os.walk(root):
        for d in dirs:
            out[os.path.relpath(os.path.join(dirpath, d), root)] = "dir"
        for f in files:
            p = os.path.join(dirpath, f)
            if os.path.islink(p):
                out[os.path.relpath(p, root)] = "link:" + os.readlink(p)
            elif not os.path.isfile(p):   # a FIFO: never opened
                out[os.path.relpath(p, root)] = "special"
            else:
                out[os.path.relpath(p, root)] = hashlib.sha1(open(p, "rb").read()).hexdigest()
    return out


def with_name(reference_path, tmp_path, name):
    text = reference_path.read_text()
    lines = [f"name = {json.dumps(name)}" if ln.startswith("name =") else ln
             for ln in text.splitlines()]
    p = tmp_path / "design.toml"
    p.write_text("\n".join(lines) + "\n")
    return p


def one_line_exit_2(argv, capsys, needle):
    assert main([str(a) for a in argv]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert len(err.splitlines()) == 1, err
    assert needle in err, err
    assert "Traceback" not in err
    one_line_exit_2.stdout = captured.out
    return err


# ---------------------------------------------------------------------------------------------
# names


@pytest.mark.parametrize("name", ["../../escape", "/any/absolute/path", "x/y", "..", ".",
                                  ".hidden", "a" * 101, "with space", "a\\b", "naïve", "", "~"])
def test_a_name_that_is_not_one_component_is_refused_before_any_work(
        name, reference_path, tmp_path, capsys, monkeypatch):
    box = tmp_path / "box"
    work = box / "work"
    work.mkdir(parents=True)
    tpl = with_name(reference_path, box, name)
    monkeypatch.chdir(work)
    before = tree(tmp_path)
    err = one_line_exit_2(["run", tpl, "--skip-build", "--skip-check", "--samples", "101"],
                          capsys, "name")
    assert "conjugate analysis" not in one_line_exit_2.stdout     # no work started
    assert tree(tmp_path) == before and not os.path.exists("/any/absolute/path")
    assert "name =" in err


@pytest.mark.parametrize("name", ["hd20-i80", "a.b_c-1", "A" * 100, "-dash", "_x", "v1.2"])
def test_names_that_are_one_component_pass(name):
    assert check_name(name) == name


def test_the_name_rule_against_path_semantics():
    """Brute force over short strings: the rule accepts exactly the strings that are a single,
    ordinary path component (no separator, not '.', '..' or hidden) of the allowed letters."""
    rng = random.Random(5)
    alphabet = "aZ09._-/\\ é~:"
    for _ in range(3000):
        s = "".join(rng.choice(alphabet) for _ in range(rng.randint(1, 5)))
        ok = True
        try:
            check_name(s)
        except DesignError:
            ok = False
        expected = (os.path.basename(s) == s and s not in (".", "..") and not s.startswith(".")
                    and all(c.isascii() and (c.isalnum() or c in "._-") for c in s))
        assert ok == expected, s


def test_a_family_member_name_uses_the_same_rule(reference_path, tmp_path):
    from gearcad.family.members import load_family

    fam = tmp_path / "f.toml"
    fam.write_text(f'[family]\nname = "f"\nbase = "{reference_path}"\n'
                   '[[member]]\nname = "../up"\n')
    with pytest.raises(DesignError, match="member 1 name = '../up'"):
        load_family(fam)


def test_a_family_name_that_is_a_path_is_refused(reference_path, tmp_path, capsys,
                                                 monkeypatch):
    fam = tmp_path / "f.toml"
    fam.write_text(f'[family]\nname = "../fam"\nbase = "{reference_path}"\n'
                   '[[member]]\nname = "a"\n')
    monkeypatch.chdir(tmp_path)
    before = tree(tmp_path)
    one_line_exit_2(["family", fam, "--skip-build", "--skip-check"], capsys, "family.name")
    assert tree(tmp_path) == before


# ---------------------------------------------------------------------------------------------
# files that are not templates


def _random_bytes(path, ref):
    path.write_bytes(random.Random(1).randbytes(3000))


def _high_bytes(path, ref):       # binary without NUL: must fail as not UTF-8
    path.write_bytes(bytes(random.Random(2).randrange(0x80, 0x100) for _ in range(3000)))


def _utf16(path, ref):
    path.write_text(ref.read_text(), encoding="utf-16")


def _latin1(path, ref):
    path.write_bytes(ref.read_text().replace("cosine", "cosinè").encode("latin-1"))


@pytest.mark.parametrize("make, needle", [
    (_random_bytes, "binary file"),
    (_high_bytes, "not UTF-8"),
    (_utf16, "UTF-16"),
    (_latin1, "not UTF-8 text (byte 0xe8 at line 15)"),
    (lambda p, ref: p.write_bytes(b""), "is empty"),
    (lambda p, ref: p.write_text("\n  \n\t\n"), "is empty"),
    (lambda p, ref: p.write_text("# " + "x" * 1_100_000 + "\n"), "larger than the limit"),
    (lambda p, ref: p.mkdir(), "is a folder"),
    (lambda p, ref: os.mkfifo(p), "not a regular file"),
    (lambda p, ref: None, "no such file"),
    (lambda p, ref: p.write_text('name = "x"\n[gear\n'), "not valid TOML"),
    (lambda p, ref: p.write_text("x = " + "9" * 5000 + "\n"), "not a usable TOML"),
])
def test_a_file_that_is_not_a_template_is_one_line(make, needle, reference_path, tmp_path,
                                                   capsys, monkeypatch):
    p = tmp_path / "t.toml"
    make(p, reference_path)
    monkeypatch.chdir(tmp_path)
    before = tree(tmp_path)
    for cmd in (["analyze", p], ["run", p, "--skip-build", "--skip-check"]):
        err = one_line_exit_2(cmd, capsys, needle)
        assert "t.toml" in err                                   # the file is named
    assert tree(tmp_path) == before


def test_an_unreadable_file_is_one_line(reference_path, tmp_path, capsys, monkeypatch):
    p = tmp_path / "t.toml"
    p.write_text(reference_path.read_text())
    p.chmod(0)
    if os.geteuid() == 0:
        # root reads any file: the refusal the system gives anyone else, made here
        import builtins

        real_open = builtins.open

        def refuse(file, *args, **kwargs):
            if str(file) == str(p):
                raise PermissionError(13, "Permission denied", str(file))
            return real_open(file, *args, **kwargs)
        monkeypatch.setattr(builtins, "open", refuse)
    one_line_exit_2(["analyze", p], capsys, "cannot be read")


def test_a_utf8_bom_template_is_read(reference_path, tmp_path):
    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + reference_path.read_bytes())
    assert read_toml(p) == read_toml(reference_path)


# ---------------------------------------------------------------------------------------------
# what already worked stays: one line, exit 2, nothing written


@pytest.mark.parametrize("edit, needle", [
    (("[gear]", "[gear]\nbogus = 1"), "gear.bogus: unknown key"),
    (("module = 0.3175", 'module = "big"'), "gear.module = 'big': must be a number"),
    (("module = 0.3175", "module = -0.3"), "gear.module = -0.3: must be > 0"),
    (("rho_a = 0.60", "rho_a = 0"), "tooth.rho_a = 0.0: must be > 0"),
    (("z_circular_spline = 162", "z_circular_spline = 163"), "multiple of wave_generator.lobes"),
    (("lf = 0.3214", "lf = 0.3514"), "tooth.lf = 0.3514: the arcs miss a common tangent by 2.9"),
])
def test_what_already_worked_stays(edit, needle, reference_path, tmp_path, capsys,
                                   monkeypatch):
    p = tmp_path / "t.toml"
    text = reference_path.read_text()
    assert edit[0] in text
    p.write_text(text.replace(edit[0], edit[1], 1))
    monkeypatch.chdir(tmp_path)
    before = tree(tmp_path)
    one_line_exit_2(["run", p, "--out", tmp_path / "out", "--skip-build", "--skip-check"],
                    capsys, needle)
    assert tree(tmp_path) == before


def test_a_huge_tooth_count_is_refused(reference_path, tmp_path, capsys):
    p = tmp_path / "t.toml"
    p.write_text(reference_path.read_text()
                 .replace("z_flexspline = 160", "z_flexspline = 10000000")
                 .replace("z_circular_spline = 162", "z_circular_spline = 10000002"))
    one_line_exit_2(["analyze", p], capsys, "gear.z_flexspline = 10000000: must lie in")


# ---------------------------------------------------------------------------------------------
# flags are reported as flags


@pytest.mark.parametrize("argv, needle", [
    (["check", "{ref}", "--angles", "1"], "argument --angles: 1 is below the least allowed, 3"),
    (["check", "{ref}", "--angles", "x"], "argument --angles: 'x' is not an integer"),
    (["check", "{ref}", "--tessellation", "nan"], "argument --tessellation"),
    (["check", "{ref}", "--contact-tol", "0"], "argument --contact-tol"),
    (["check", "{ref}", "--cup-length", "-4"], "argument --cup-length"),
    (["check", "{ref}", "--coning", "1", "inf", "1"], "argument --coning"),
    (["check", "{ref}", "--backlash-teeth", "0"], "argument --backlash-teeth"),
    (["run", "{ref}", "--angles", "2"], "argument --angles"),
    (["run", "{ref}", "--samples", "5"], "argument --samples"),
    (["analyze", "{ref}", "--samples", "1e9"], "argument --samples"),
    (["build", "{ref}", "--stl-tolerance", "0"], "argument --stl-tolerance"),
    (["build", "{ref}", "--samples", "-3"], "argument --samples"),
    (["sensitivity", "{ref}", "--monte-carlo", "-1"], "argument --monte-carlo"),
    (["render", "x.stl", "--png", "x.png", "--elev", "100"], "argument --elev"),
    (["family", "{ref}", "--jobs", "0"], "argument --jobs"),
    (["family", "{ref}", "--timeout", "-1"], "argument --timeout"),
])
def test_a_bad_flag_is_named_as_the_flag(argv, needle, reference_path, tmp_path, capsys,
                                         monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = [a.replace("{ref}", str(reference_path)) for a in argv]
    err = one_line_exit_2(argv, capsys, needle)
    assert "check." not in err and not any(tmp_path.iterdir())


# ---------------------------------------------------------------------------------------------
# render's inputs


def _binary_stl(path, triangles):
    with open(path, "wb") as fh:
        fh.write(b"\0" * 80 + struct.pack("<I", len(triangles)))
        for tri in triangles:
            fh.write(struct.pack("<12fH", 0, 0, 0, *[c for v in tri for c in v], 0))


TETRA = [((0, 0, 0), (1, 0, 0), (0, 1, 0)), ((0, 0, 0), (0, 1, 0), (0, 0, 1)),
         ((0, 0, 0), (0, 0, 1), (1, 0, 0)), ((1, 0, 0), (0, 0, 1), (0, 1, 0))]


@pytest.mark.parametrize("make, needle", [
    (lambda p: p.with_suffix(".step").write_text("ISO-10303-21;\nEND-ISO-10303-21;\n"),
     "no solid in the STEP file"),
    (lambda p: p.with_suffix(".step").write_text('name = "x"\n'), "not a STEP file"),
    (lambda p: None, "no such file"),
    (lambda p: p.mkdir(), "is a folder"),
    (lambda p: p.write_text('name = "x"\n'), "not a valid STL"),
    (lambda p: p.write_bytes(b"\0" * 84), "not a valid STL"),
    (lambda p: (_binary_stl(p, TETRA), p.write_bytes(p.read_bytes()[:-20])), "not a valid STL"),
    (lambda p: p.with_suffix(".obj").write_text("v 0 0 0\n"), "not an STL or STEP file"),
    (lambda p: os.mkfifo(p), "not a regular file"),
])
def test_render_refuses_what_it_cannot_read_in_one_line(make, needle, tmp_path, capsys,
                                                        monkeypatch):
    monkeypatch.chdir(tmp_path)
    p = tmp_path / "part.stl"
    make(p)
    arg = next((q for q in (p.with_suffix(".step"), p.with_suffix(".obj")) if q.exists()), p)
    before = tree(tmp_path)
    err = one_line_exit_2(["render", arg, "--png", tmp_path / "x.png"], capsys, needle)
    assert arg.name in err
    assert tree(tmp_path) == before


def test_render_draws_a_binary_and_an_ascii_stl(tmp_path, capsys):
    pytest.importorskip("trimesh")
    b = tmp_path / "tetra.stl"
    _binary_stl(b, TETRA)
    a = tmp_path / "ascii.stl"
    facets = "".join("facet normal 0 0 0\nouter loop\n" + "".join(
        f"vertex {x + 2} {y} {z}\n" for x, y, z in tri) + "endloop\nendfacet\n" for tri in TETRA)
    a.write_text(f"solid t\n{facets}endsolid t\n")
    png = tmp_path / "x.png"
    assert main(["render", str(b), str(a), "--png", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_render_reads_a_step_part_through_the_cad_layer(tmp_path, capsys):
    b3d = pytest.importorskip("build123d")
    step = tmp_path / "block.step"
    b3d.export_step(b3d.Box(10, 6, 4) - b3d.Cylinder(2, 10), str(step))
    png = tmp_path / "block.png"
    assert main(["render", str(step), "--png", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(os.listdir(tmp_path)) == ["block.png", "block.step"]   # no mesh left


def test_render_png_must_be_named_png(tmp_path, capsys):
    b = tmp_path / "tetra.stl"
    _binary_stl(b, TETRA)
    one_line_exit_2(["render", b, "--png", tmp_path / "x.jpg"], capsys, "--png")


# ---------------------------------------------------------------------------------------------
# the path check: symbolic links and '..' under the output root


def test_a_symlinked_design_folder_leading_outside_is_refused(reference_path, tmp_path, capsys):
    root, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    root.mkdir()
    elsewhere.mkdir()
    (root / "hd20-i80-published").symlink_to(elsewhere)
    before = tree(tmp_path)
    err = one_line_exit_2(["run", reference_path, "--out", root, "--skip-build",
                           "--skip-check", "--samples", "101"], capsys, "symbolic link")
    assert "outside the output root" in err
    assert tree(tmp_path) == before


def test_a_symlinked_file_in_the_folder_is_replaced_not_written_through(reference_path,
                                                                        tmp_path, capsys):
    root, victim = tmp_path / "out", tmp_path / "victim.json"
    victim.write_text("keep me")
    (root / "hd20-i80-published").mkdir(parents=True)
    (root / "hd20-i80-published" / "analysis.json").symlink_to(victim)
    assert main(["run", str(reference_path), "--out", str(root), "--skip-build",
                 "--skip-check", "--samples", "101"]) == 0
    assert victim.read_text() == "keep me"
    written = root / "hd20-i80-published" / "analysis.json"
    assert not written.is_symlink() and json.loads(written.read_text())["name"]


def test_dotdot_in_out_is_resolved_once_and_nothing_goes_outside(reference_path, tmp_path,
                                                                 capsys, monkeypatch):
    (tmp_path / "a").mkdir()
    monkeypatch.chdir(tmp_path / "a")
    assert main(["run", str(reference_path), "--out", "../b/../c", "--skip-build",
                 "--skip-check", "--samples", "101"]) == 0
    assert sorted(tree(tmp_path)) == ["a", "c", "c/hd20-i80-published",
                                      "c/hd20-i80-published/analysis.json",
                                      "c/hd20-i80-published/conjugate.png",
                                      "c/hd20-i80-published/result.json"]


def test_every_writer_refuses_a_path_outside_the_active_root(tmp_path):
    root = tmp_path / "out"
    (tmp_path / "link").symlink_to(tmp_path, target_is_directory=True)
    with outputs.output_root(root):
        (root / "d").mkdir()
        (root / "d" / "up").symlink_to(tmp_path, target_is_directory=True)
        for bad in (root / ".." / "x.json", root / "d" / "up" / "x.json", tmp_path / "x.json",
                    root / "d" / ".." / ".." / "x.json"):
            with pytest.raises(DesignError, match="outside the output root"):
                outputs.write_json(bad, {"a": 1})
            with pytest.raises(DesignError, match="outside the output root"):
                with outputs.atomic_dir(bad.with_suffix("")):
                    pass
        outputs.write_json(root / "d" / ".." / "ok.json", {"a": 1})     # '..' that stays in
    assert sorted(tree(tmp_path)) == ["link", "out", "out/d", "out/d/up", "out/ok.json"]
    outputs.write_json(tmp_path / "free.json", {})    # no command running: the caller's path


def test_out_that_is_a_file_is_one_line(reference_path, tmp_path, capsys):
    f = tmp_path / "out"
    f.write_text("a file")
    one_line_exit_2(["build", reference_path, "--out", f, "--formats", "dxf"], capsys, "--out")


def test_a_design_loads_after_all_of_this(reference_path):
    assert load_design(reference_path).name == "hd20-i80-published"


def test_a_planted_lock_link_is_not_followed(reference_path, tmp_path, capsys):
    root = tmp_path / "out"
    root.mkdir()
    (root / ".hd20-i80-published.gearcad.lock").symlink_to(tmp_path / "created-outside")
    one_line_exit_2(["run", reference_path, "--out", root, "--skip-build", "--skip-check",
                     "--samples", "101"], capsys, "cannot open the lock")
    assert not (tmp_path / "created-outside").exists()
    assert sorted(os.listdir(root)) == [".hd20-i80-published.gearcad.lock"]


def test_an_out_the_system_refuses_is_one_line(reference_path, capsys):
    if not os.path.isdir("/proc/self"):
        pytest.skip("needs /proc")
    one_line_exit_2(["run", reference_path, "--out", "/proc/no-such-root", "--skip-build",
                     "--skip-check", "--samples", "101"], capsys, "'/proc/no-such-root':")
