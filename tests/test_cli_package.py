"""The command line as a package: one module per command, the train options made from
TrainConfig's fields (their help is the field's metadata["help"], said once)."""

import dataclasses

import pytest

from spacerl.cli import COMMAND_MODULES, build_parser
from spacerl.cli.train import FIELD_OPTIONS
from spacerl.config import TrainConfig
from tests.cli_helpers import one_error, run


def _train_actions():
    sub = next(a for a in build_parser()._actions if a.dest == "command").choices["train"]
    return {a.option_strings[0]: a for a in sub._actions if a.option_strings}


def test_every_command_is_a_module_with_add_parser_and_run():
    commands = next(a for a in build_parser()._actions if a.dest == "command").choices
    assert list(commands) == list(COMMAND_MODULES)
    for name, module in COMMAND_MODULES.items():
        assert callable(module.add_parser) and callable(module.run), name


def test_field_options_take_their_help_from_the_field():
    actions = _train_actions()
    fields = {f.name: f for f in dataclasses.fields(TrainConfig)}
    assert len({o.field for o in FIELD_OPTIONS}) == len(FIELD_OPTIONS)
    for opt in FIELD_OPTIONS:
        meaning = fields[opt.field].metadata["help"]
        assert actions[opt.flag].help.startswith(meaning.replace("%", "%%")), opt.flag
    for flag in ("--batch-size", "--hd0", "--h-c", "--num-envs", "--device", "--env-arg", "--order", "--fixed-hd"):
        assert flag in {o.flag for o in FIELD_OPTIONS}, flag


def _value_of(action):
    if action.nargs == 0:
        return []
    if action.choices:
        return [next(iter(action.choices))]
    return ["a=1" if action.metavar == "KEY=VALUE" else "1"]


@pytest.mark.parametrize("opt", [o for o in FIELD_OPTIONS if o.field != "updates"], ids=lambda o: o.flag)
def test_resume_refuses_every_field_option(opt, tmp_path, capsys):
    action = _train_actions()[opt.flag]
    rc, _, err = run(capsys, "train", "--resume", tmp_path / "r", opt.flag, *_value_of(action))
    assert f"(got {opt.flag})" in one_error(rc, err)
