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
