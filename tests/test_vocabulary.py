"""The option vocabulary: messages name options in braces; the library reads them as parameter
names, a command as its flags, spelled once at its one error handler (issue 32)."""

from __future__ import annotations

import pytest

from models.errors import AAMError, OptionError, RulesError, name_options

from checkers import vocabulary
from checkers.cli import FLAGS
from checkers.cli.common import entry_point


def test_a_message_reads_as_parameter_names_in_the_library():
    error = OptionError("{seed} needs {sample}; {sample:0} is not a sample")
    assert str(error) == "seed needs sample; sample=0 is not a sample"
    assert error.spelled(FLAGS) == "--seed needs --sample; --sample 0 is not a sample"
    assert error.spelled({"records": "--results, --oracle"}) == str(error)  # unlisted names stay names


def test_braces_that_are_not_options_are_left_alone():
    assert name_options('must be an object {"equipped": [aircraft, ...]}') == 'must be an object {"equipped": [aircraft, ...]}'
    assert vocabulary.spell("{records} and {not_an_option}", FLAGS) == "--results, --oracle and {not_an_option}"
    assert str(RulesError("a table {Bad}")) == "a table {Bad}"  # not a lower-case identifier


@pytest.mark.parametrize("error", [OptionError, RulesError, AAMError])
def test_a_command_prints_the_flags_on_one_line_and_exits_2(error, capsys):
    def main(argv):
        raise error("{p_lost} must be in [0, 1], not 2;\n{equipped} names aircraft {lost_messages:1}")

    assert entry_point("a-command", main)([]) == 2
    err = capsys.readouterr().err
    assert err == "a-command: error: --p-lost must be in [0, 1], not 2; --equipped names aircraft --lost-messages 1\n"


def test_the_verdicts_are_those_of_the_reports():
    from checkers.api import VERDICTS
    from checkers.engines.base import HOLDS, UNKNOWN, VIOLATION

    assert VERDICTS == (HOLDS, VIOLATION, UNKNOWN, vocabulary.INTERRUPTED) == ("holds", "violation", "unknown", "interrupted")


def test_the_users_braces_are_never_read_as_options(tmp_path, capsys):
    # a path and a value with braces in them, quoted in a message (issue 32: `{n}` in a path read `--n`)
    from models.errors import verbatim

    from checkers.atomic import check_output_file
    from checkers.cli.common import int_at_least

    missing = tmp_path / "{n}" / "{sample:3}" / "x.json"
    with pytest.raises(OptionError) as caught:
        check_output_file(missing, option="{trace_out}")
    assert str(caught.value) == f"cannot write trace_out {missing}: directory {missing.parent} does not exist"
    assert caught.value.spelled(FLAGS).startswith(f"cannot write --trace-out {missing}:")
    assert str(OptionError(f"{{seed}} {verbatim('{{seed}}')}")) == "seed {{seed}}"
    import argparse

    with pytest.raises(argparse.ArgumentTypeError) as bad:
        int_at_least(1)("{n}")
    assert "'{n}' is not an integer" in str(bad.value).replace("{{", "{").replace("}}", "}")
    from checkers.cli.check_safety import main

    assert main(["--n", "{n}"]) == 2
    assert "'{n}' is not an integer" in capsys.readouterr().err


def test_only_the_vocabularys_names_are_options():
    assert str(OptionError("{seed} and {not_an_option_name}")) == "seed and {not_an_option_name}"
