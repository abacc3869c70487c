"""tests/compile_memo.py keeps a compile's result only for what it was made from: the same name, files
and cache folder give the kept value, a change to any of them compiles again."""
import compile_memo


def test_a_result_is_kept_for_its_name_files_and_cache_folder_only(tmp_path, monkeypatch):
    made = []

    def make(value):
        return lambda: made.append(value) or value

    src = tmp_path / "test_source.py"
    src.write_text("A = 1\n")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "src-a"))
    assert compile_memo.memo(["k", "sig"], [src], make(1)) == 1
    assert compile_memo.memo(["k", "sig"], [src], make(2)) == 1          # kept
    assert compile_memo.memo(["k", "other"], [src], make(3)) == 3        # another compile
    src.write_text("A = 2\n")
    assert compile_memo.memo(["k", "sig"], [src], make(4)) == 4          # the test file changed
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "src-b"))
    assert compile_memo.memo(["k", "sig"], [src], make(5)) == 5          # the sources' state changed
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert compile_memo.memo(["k", "sig"], [src], make(6)) == 6          # no cache: always made
    assert made == [1, 3, 4, 5, 6]


def test_a_damaged_file_is_made_again(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert compile_memo.memo(["k"], [], lambda: 1) == 1
    (kept,) = (tmp_path / "inspected").glob("*.json")
    kept.write_text("{trunc")
    assert compile_memo.memo(["k"], [], lambda: 2) == 2
