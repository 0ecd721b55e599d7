"""The progress bar of the structured H_fb search (diagrams/search_progress.py)."""

from diagrams.search_progress import SearchBar, search_progress


def test_the_bar_counts_candidates_and_shows_the_stage(capsys):
    with search_progress(True, description="search") as bar:
        assert isinstance(bar, SearchBar)
        for k in range(1, 6):
            bar("joint 1", k)
        bar("MIMO", 5)  # a joint searched in a worker is counted when it returns: a jump or none
        bar("MIMO", 9)
        assert bar.count == 9
    err = capsys.readouterr().err
    assert "search" in err and "9 candidates" in err and "MIMO" in err


def test_no_bar_when_not_asked_or_not_on_a_terminal(capsys):
    with search_progress(False) as bar:
        assert bar is None
    with search_progress(None) as bar:  # pytest's standard error is no terminal
        assert bar is None
    assert capsys.readouterr().err == ""
