"""The commands' comma-separated options: one parser for all, and an empty list is a usage error
(one line naming the option, exit code 2) before anything runs."""

from __future__ import annotations

import pytest

from harness.cli import main
from harness.commands._args import comma_list
from harness.errors import HarnessUsageError


def test_items_are_stripped_and_empty_ones_dropped():
    assert comma_list(" none, ,tidy ,") == ["none", "tidy"]
    assert comma_list("tidy") == ["tidy"]
    assert comma_list(" , ") == []  # no option named: an empty list is the caller's to judge


def test_an_empty_list_names_its_option():
    with pytest.raises(HarnessUsageError, match=r"^--variants is empty$"):
        comma_list(" , ", "--variants")


@pytest.mark.parametrize(("argv", "message"), [
    (["run", "tio", "--variants", " , "], "harness run: error: --variants is empty"),
    (["run", "tio", "--compare", ","], "harness run: error: --compare is empty"),
    (["regress", "--worsen", ","], "harness regress: error: --worsen is empty"),
    (["regress", "--swap", " ,"], "harness regress: error: --swap is empty"),
])
def test_the_cli_says_which_option_is_empty(argv, message, capsys, tmp_path):
    assert main(argv + (["--out", str(tmp_path)] if argv[0] == "run" else [])) == 2
    assert capsys.readouterr().err.strip() == message
    assert not any(tmp_path.iterdir())  # nothing ran
