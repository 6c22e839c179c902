"""Tool flags from settings declarations: ``--help`` text, argparse check, flag names."""

import argparse
import math

import pytest

from ppc_ros.bags.cli import _parser as bag_parser
from ppc_ros.bags.play_options import FLAGS, PlayOptions
from ppc_ros.control.tuning import EvolutionSettings
from ppc_ros.errors import ConfigError
from ppc_ros.settings import declarations
from ppc_ros.tools.options import option_help, option_type
from ppc_ros.tools.supervise import SupervisionPolicy
from ppc_ros.tools.tune import _parser as tune_parser


def _help_of(parser: argparse.ArgumentParser, flag: str) -> str:
    action = next(a for a in parser._actions if flag in a.option_strings)
    return parser._get_formatter()._expand_help(action)


def _play_parser() -> argparse.ArgumentParser:
    sub = next(a for a in bag_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices['play']


def test_help_shows_doc_unit_range_and_the_flags_default():
    text = option_help(PlayOptions, 'start_offset_s') % {'default': 2.5}
    assert text == "skip this much of the bag's beginning (default 2.5 s, range [0, inf))"
    assert option_help(SupervisionPolicy, 'respawn', 'on') == \
        'start a dead respawnable node (planner, controller, obstacles, global_planner) ' \
        'again (default on)'
    with pytest.raises(KeyError, match='population_size'):
        option_help(EvolutionSettings, 'population_size')


def test_tool_help_is_the_declaration_with_the_tools_own_default():
    tune = tune_parser()
    meta = {name: m for name, _, m in declarations(EvolutionSettings)}
    for flag, name, default in (('--population', 'population', 10),
                                ('--generations', 'generations', 15),
                                ('--tournament', 'tournament_size', 5),
                                ('--stagnation', 'stagnation_generations', 6),
                                ('--seed', 'seed', 0)):
        text = _help_of(tune, flag)
        assert text.startswith(meta[name].doc) and f'default {default},' in text, flag
        assert meta[name].range_text() in text
    assert _help_of(_play_parser(), '--rate') == \
        'playback speed factor (default 1.0, range (0, inf))'


def test_option_type_checks_with_the_declaration():
    parse = option_type(SupervisionPolicy, 'max_respawns')
    assert parse('2') == 2 and type(parse('2')) is int
    for text, shown in (('-1', '-1'), ('1.5', "'1.5'"), ('x', "'x'")):
        with pytest.raises(argparse.ArgumentTypeError) as info:
            parse(text)
        assert str(info.value) == f'expected an integer in [0, inf), got {shown}'
    stall = option_type(SupervisionPolicy, 'stall_timeout_s')
    assert stall('0.5') == 0.5 and stall('inf') == math.inf  # never a stall, as before
    with pytest.raises(argparse.ArgumentTypeError, match='got nan'):
        stall('nan')
    with pytest.raises(TypeError, match='int and float'):
        option_type(SupervisionPolicy, 'respawn')


def test_graph_flags_are_rejected_naming_the_flag(capsys):
    from ppc_ros.tools.graph.cli import main

    for argv, flag in ((['--max-respawns', '-1'], '--max-respawns'),
                       (['--heartbeat-timeout', '-0.5'], '--heartbeat-timeout')):
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 2
        err = capsys.readouterr().err
        assert f'argument {flag}: expected a number' in err or \
            f'argument {flag}: expected an integer' in err


def test_every_play_field_has_its_flag_and_errors_name_it():
    play = _play_parser()
    flags = {s for a in play._actions for s in a.option_strings}
    assert set(FLAGS) == {name for name, _, _ in declarations(PlayOptions)}
    assert set(FLAGS.values()) <= flags
    for name, value in (('rate', 0.0), ('start_offset_s', math.inf), ('clock_hz', -1.0),
                        ('wait_subscribers_s', -1.0), ('live_port', 65536), ('loop', 1)):
        with pytest.raises(ConfigError, match=f'^play: {FLAGS[name]}: expected'):
            PlayOptions(**{name: value})
    # as before: an infinite rate plays as fast as it can, an infinite wait waits for all
    assert PlayOptions(rate=math.inf, wait_subscribers_s=math.inf).rate == math.inf


def test_play_flags_build_the_options():
    args = _play_parser().parse_args(['bag', '--clock', '--live', '--port', '0'])
    assert (args.clock, args.live, args.port) == (100.0, True, 0)
    args = _play_parser().parse_args(['bag'])
    opts = PlayOptions(rate=args.rate, clock_hz=args.clock, live=args.live,
                       live_port=args.port, start_offset_s=args.start_offset,
                       wait_subscribers_s=args.wait_subscribers)
    assert opts == PlayOptions()  # the flags' defaults are the declared ones
    assert not opts.clock_hz and not opts.live
