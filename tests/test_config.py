"""Config contract: specs, params files (the CLI's and a node's), validation, YAML tags."""

from __future__ import annotations

import math
import re
import shutil
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dock_bags
from dock_interfaces_py import params as specs
from dock_interfaces_py.errors import ParameterValueError
from dock_sim.core.config import (SimConfig, load_params_file, load_sim_config,
                                  publish_period_steps, rclpy_parameters)
from dock_sim.errors import ConfigError
from dock_sim.core.scenarios import load_scenarios, parse_scenarios
from dock_sim.resources import default_config_dir
from dock_sim import cli
from graph import Graph, NodeProcess

STARTUP = 30.0        # s for a node process to come up and be discovered


@pytest.mark.unit
def test_shipped_platform_file_matches_the_spec_defaults() -> None:
    """config/platform.yaml states every core parameter, and the same values as the specs."""
    values = load_params_file(default_config_dir() / 'platform.yaml', 'physics_node')
    assert set(values) == set(specs.CORE_SPECS)
    for name, value in values.items():
        assert specs.CORE_SPECS[name].validate(value) == specs.CORE_SPECS[name].default, name


@pytest.mark.unit
def test_shipped_scenarios_are_table_ii() -> None:
    scenarios = load_scenarios()
    assert [s.name for s in scenarios] == ['table2_case1', 'table2_case2']
    assert scenarios[0].as_dict() == {'relative_velocity': 0.4, 'pitch_deg': 0.0}
    assert scenarios[1].as_dict() == {'relative_velocity': 0.4, 'pitch_deg': 10.0}


@pytest.mark.unit
def test_namespaced_section_applies(tmp_path: Path) -> None:
    path = tmp_path / 'p.yaml'
    path.write_text('/two_body/physics_node:\n  ros__parameters:\n    model: two_body\n'
                    '/other_node:\n  ros__parameters:\n    pitch_deg: 5.0\n')
    config = load_sim_config([path])
    assert config.model.value == 'two_body'
    assert config.initial.pitch_deg == 0.0


@pytest.mark.unit
@pytest.mark.parametrize(('text', 'fragment'), [
    ('/**:\n  ros__parameters:\n    chaser:\n      mas: 10.0\n', 'chaser.mas: unknown'),
    ('/**:\n  ros__parameters:\n    buffer: {stiffness: 15000}\n', 'buffer.stiffness'),
    ('/**:\n  ros__parameters:\n    pitch_deg: [1\n', 'not valid YAML'),
    ('/**:\n  pitch_deg: 1.0\n', 'no ros__parameters'),
    ('- a\n- b\n', 'top level'),
    ('/**:\n  ros__parameters:\n    ring: {polygons: 2}\n', 'ring.polygons'),
])
def test_bad_params_files_name_the_problem(tmp_path: Path, text: str, fragment: str) -> None:
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises((ConfigError, ParameterValueError)) as info:
        load_sim_config([path])
    assert fragment in str(info.value)
    assert '\n' not in str(info.value)


@pytest.mark.unit
@pytest.mark.parametrize(('name', 'value'), [
    ('chaser.mass', float('nan')),        # NaN fails every comparison: rejected explicitly
    ('chaser.mass', float('inf')),
    ('chaser.mass', -1.0),
    ('target.mass', 0.0),
    ('pitch_deg', 200.0),
    ('pitch_deg', -90.5),
    ('roll_deg', 30.5),
    ('roll_deg', float('-inf')),
    ('roll_deg', 5),                      # an integer for a double
    ('lateral_velocity', 0.6),
    ('lateral_velocity', -0.51),
    ('lateral_velocity', float('nan')),
    ('lateral_velocity', '0.1'),
    ('ring.polygons', 2),
    ('ring.polygons', 3.0),               # a double for an integer
    ('time_step', 15),                    # an integer for a double, as rclpy rejects it
    ('relative_velocity', 'fast'),
    ('relative_velocity', True),          # bool is not a number here
    ('chaser.inertia', (1.0, 2.0)),       # wrong length
    ('chaser.inertia', (1.0, 2.0, -3.0)),
    ('model', 'three_body'),
    ('no.such.parameter', 1.0),
])
def test_invalid_values_are_rejected_with_the_range(name: str, value: object) -> None:
    with pytest.raises(ParameterValueError) as info:
        SimConfig.from_params({name: value})
    message = str(info.value)
    assert message.startswith(f'{name}:')
    if name in specs.CORE_SPECS:
        assert 'allowed' in message


@pytest.mark.unit
@pytest.mark.parametrize(('name', 'value', 'allowed'), [
    ('lateral_velocity', 0.6, 'allowed: a double in [-0.5, 0.5] m/s'),
    ('roll_deg', -31.0, 'allowed: a double in [-30, 30] deg'),
])
def test_new_initial_conditions_name_their_range(name: str, value: float, allowed: str) -> None:
    with pytest.raises(ParameterValueError) as info:
        SimConfig.from_params({name: value})
    assert str(info.value) == f'{name}: {value!r} (double) rejected; {allowed}'


@pytest.mark.unit
def test_lateral_rate_and_roll_travel_in_scenarios_and_params_files(tmp_path: Path) -> None:
    scenario = parse_scenarios({'scenario_names': ('drift',), 'drift.lateral_velocity': 0.1,
                                'drift.roll_deg': 5.0})[0]
    assert scenario.as_dict() == {'lateral_velocity': 0.1, 'roll_deg': 5.0}
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n    lateral_velocity: -0.04\n'
                    '    roll_deg: 4.0\n')
    initial = load_sim_config([path]).initial
    assert (initial.lateral_velocity, initial.roll_deg) == (-0.04, 4.0)


@pytest.mark.unit
def test_cross_field_checks_name_the_parameter() -> None:
    with pytest.raises(ParameterValueError, match=r'^ring\.mass:'):
        SimConfig.from_params({'ring.mass': 900.0, 'target.mass': 1000.0})
    with pytest.raises(ParameterValueError, match=r'^ring\.face_width:'):
        SimConfig.from_params({'ring.diameter': 0.2, 'ring.face_width': 0.5})


@pytest.mark.unit
@pytest.mark.parametrize(('time_step', 'rate', 'period'), [
    (0.001, 1000.0, 1),
    (0.001, 500.0, 2),
    (0.0005, 100.0, 20),
    (1.0e-4, 1000.0 / 3.0, 30),   # a rate that is not a whole number of Hz
])
def test_publish_period_is_a_whole_number_of_steps(time_step: float, rate: float,
                                                   period: int) -> None:
    assert publish_period_steps(time_step, rate) == period


@pytest.mark.unit
@pytest.mark.parametrize(('time_step', 'rate', 'changed', 'fragments'), [
    # 3.33 steps; the allowed rates at 1 kHz are 1000, 500, 333.333, ... Hz.
    (0.001, 300.0, (), ['publish_rate: 300.0 rejected', '1000, 500, 333.333, ... Hz']),
    # Half a step: faster than the physics.
    (0.001, 2000.0, (), ['publish_rate: 2000.0 rejected', 'is 0.5']),
    # Only time_step is being set, so it is the one named.
    (0.0003, 1000.0, ('time_step',), ['time_step: 0.0003 rejected',
                                      '0.001, 0.0005, 0.000333333, ... s']),
    (0.0003, 1000.0, ('time_step', 'publish_rate'), ['publish_rate: 1000.0 rejected']),
])
def test_publish_period_errors_name_the_parameter_and_what_is_allowed(
        time_step: float, rate: float, changed: tuple[str, ...], fragments: list[str]) -> None:
    with pytest.raises(ParameterValueError) as info:
        publish_period_steps(time_step, rate, changed)
    message = str(info.value)
    assert 'whole number of time steps' in message and '\n' not in message
    for fragment in fragments:
        assert fragment in message


@pytest.mark.unit
def test_a_params_file_publish_rate_is_checked_as_the_node_checks_it(tmp_path: Path) -> None:
    """dock-sim simulate reads the node's params file: a rate the node refuses fails there."""
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n    publish_rate: 300.0\n')
    where = re.escape(str(path))
    with pytest.raises(ConfigError, match=rf'^{where}: publish_rate: 300.0 rejected'):
        load_sim_config([path])
    path.write_text('/**:\n  ros__parameters:\n    publish_rate: 500.0\n')
    assert load_sim_config([path]).time_step == 0.001
    with pytest.raises(ParameterValueError, match=r'^time_step: 0.0003 rejected'):
        load_sim_config([path], {'time_step': 0.0003})
    path.write_text('/**:\n  ros__parameters:\n    publish_rate: .nan\n')
    with pytest.raises(ConfigError, match=rf'^{where}: publish_rate: nan'):
        load_sim_config([path])


@pytest.mark.unit
def test_round_trip_through_params() -> None:
    config = SimConfig.from_params({'pitch_deg': 10.0, 'model': 'two_body', 'roll_deg': -4.0,
                                    'lateral_velocity': 0.1})
    assert SimConfig.from_params(config.to_params()) == config
    assert set(config.to_params()) == set(specs.CORE_SPECS)


DOUBLE_SPECS = [s for s in specs.CORE_PARAMS if s.type is specs.ParamType.DOUBLE]


@pytest.mark.unit
@settings(max_examples=300, deadline=None)
@given(st.sampled_from(DOUBLE_SPECS), st.floats(allow_nan=True, allow_infinity=True))
def test_double_validation_property(spec: specs.ParamSpec, value: float) -> None:
    """A double is accepted exactly when it is finite and inside the inclusive range."""
    assert spec.minimum is not None and spec.maximum is not None
    inside = math.isfinite(value) and spec.minimum <= value <= spec.maximum
    try:
        assert spec.validate(value) == value
        accepted = True
    except ParameterValueError as err:
        accepted = False
        assert str(err).startswith(spec.name)
    assert accepted == inside


@pytest.mark.unit
@settings(max_examples=200, deadline=None)
@given(st.text(max_size=20))
def test_cli_parse_never_raises_anything_but_a_parameter_error(text: str) -> None:
    for spec in specs.CORE_PARAMS:
        try:
            spec.parse(text)
        except ParameterValueError:
            pass


@pytest.mark.unit
def test_the_longest_string_a_parameter_takes_is_documented_and_enforced() -> None:
    output = next(s for s in specs.RECORDER_NODE_PARAMS if s.name == 'output')
    assert output.validate('p' * specs.MAX_STRING_LENGTH) == 'p' * specs.MAX_STRING_LENGTH
    with pytest.raises(ParameterValueError, match=(
            f"output: 'p+… \\(string of {specs.MAX_STRING_LENGTH + 1} characters\\) rejected; "
            f'allowed: a string of at most {specs.MAX_STRING_LENGTH} characters$')):
        output.validate('p' * (specs.MAX_STRING_LENGTH + 1))
    topics = next(s for s in specs.RECORDER_NODE_PARAMS if s.name == 'topics')
    assert len(topics.validate(['/t'] * specs.MAX_ARRAY_LENGTH)) == specs.MAX_ARRAY_LENGTH
    for too_long in (['/t'] * (specs.MAX_ARRAY_LENGTH + 1), ['/' + 't' * specs.MAX_STRING_LENGTH]):
        with pytest.raises(ParameterValueError, match='allowed: a list of at most 256 strings'):
            topics.validate(too_long)


# -- params files ---------------------------------------------------------------------------------

MARKER_NAME = 'yaml_tag_was_executed'


def params_files(directory: Path) -> dict[str, str]:
    """Bad params files by kind: their text."""
    marker = directory / MARKER_NAME
    return {
        'unknown-key': '/**:\n  ros__parameters:\n    chaser:\n      mas: 10.0\n',
        'bad-yaml': '/**:\n  ros__parameters:\n    pitch_deg: [1.0\n    yaw_deg: 2.0\n',
        # safe_load (CLI) refuses to construct it; rcl's C parser (node) reads plain strings,
        # which the spec rejects. Either way nothing runs.
        'python-tag': ('/**:\n  ros__parameters:\n    pitch_deg: !!python/object/apply:os.system'
                       f' ["touch {marker}"]\n'),
    }


CLI_FILE_ERRORS = {
    'unknown-key': 'chaser.mas: unknown parameter; did you mean chaser.mass?',
    'bad-yaml': "not valid YAML at line 4: expected ',' or ']'",
    'python-tag': "could not determine a constructor for the tag "
                  "'tag:yaml.org,2002:python/object/apply:os.system'",
}


NODE_FILE_ERRORS = {
    'unknown-key': 'chaser.mas: unknown parameter; did you mean chaser.mass?',
    'bad-yaml': "Couldn't parse params file",
    'python-tag': 'pitch_deg: (',
}


@pytest.mark.unit
@pytest.mark.parametrize('kind', list(CLI_FILE_ERRORS))
def test_simulate_refuses_a_bad_params_file(tmp_path: Path, kind: str,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / f'{kind}.yaml'
    path.write_text(params_files(tmp_path)[kind])
    code = cli.main(['simulate', '--params', str(path), '--json', str(tmp_path / 'r.json')])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count('\n') == 1 and err.startswith('dock-sim simulate: error: '), err
    assert err.startswith(f'dock-sim simulate: error: {path}: ') and CLI_FILE_ERRORS[kind] in err
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # no marker, no output


def error_lines(process: NodeProcess) -> list[str]:
    """stderr without rcl's own log lines (rcl logs a failed argument parse itself) and
    pybullet's banner."""
    return [ln for ln in process.stderr().splitlines()
            if not ln.startswith('[') and not ln.startswith('pybullet build time')]


@pytest.mark.graph
@pytest.mark.parametrize('kind', list(NODE_FILE_ERRORS))
def test_physics_node_refuses_a_bad_params_file_at_startup(tmp_path: Path, kind: str) -> None:
    path = tmp_path / f'{kind}.yaml'
    path.write_text(params_files(tmp_path)[kind])
    with Graph(tmp_path / 'graph') as graph:
        node = graph.physics_node(params_files=(path,))
        assert node.wait(STARTUP) == 2, node.logs()
        errors = node.stderr()
        lines = error_lines(node)
        assert len(lines) == 1 and lines[0].startswith('physics_node: error: '), errors
        assert NODE_FILE_ERRORS[kind] in lines[0], errors
        assert 'Traceback' not in errors
    assert graph.leftovers() == []
    assert not (tmp_path / MARKER_NAME).exists()


@pytest.mark.graph
def test_scenario_node_refuses_a_params_file_rcl_cannot_parse(tmp_path: Path) -> None:
    path = tmp_path / 'bad.yaml'
    path.write_text(params_files(tmp_path)['bad-yaml'])
    with Graph(tmp_path / 'graph') as graph:
        node = graph.scenario_node(path)
        assert node.wait(STARTUP) == 2, node.logs()
        lines = error_lines(node)
        assert len(lines) == 1 and lines[0].startswith(
            "scenario_node: error: failed to initialize rcl: Couldn't parse params file"), \
            node.logs()
        assert 'Traceback' not in node.stderr()


# -- property tests of validation, beyond tests/test_config.py ------------------------------------

INT_SPECS = [s for s in specs.CORE_PARAMS if s.type is specs.ParamType.INTEGER]


ARRAY_SPECS = [s for s in specs.CORE_PARAMS if s.type is specs.ParamType.DOUBLE_ARRAY]


ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)


SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-2**70, 2**70), ANY_FLOAT,
                    st.text(max_size=8))


VALUES = st.one_of(SCALARS, st.lists(ANY_FLOAT, max_size=4).map(tuple),
                   st.lists(SCALARS, max_size=4).map(tuple))


CROSS_FIELD = {'ring.mass', 'ring.face_width', 'duration', 'buffer.stroke_min'}


@pytest.mark.unit
@settings(max_examples=200, deadline=None)
@given(st.sampled_from(INT_SPECS), st.integers(-2**70, 2**70))
def test_integer_validation_property(spec: specs.ParamSpec, value: int) -> None:
    assert spec.minimum is not None and spec.maximum is not None
    inside = spec.minimum <= value <= spec.maximum
    try:
        accepted = spec.validate(value) == value
    except ParameterValueError as err:
        accepted = False
        assert str(err).startswith(f'{spec.name}: {value!r} (integer) rejected; allowed: ')
    assert accepted == inside


@pytest.mark.unit
@settings(max_examples=200, deadline=None)
@given(st.sampled_from(ARRAY_SPECS), st.lists(ANY_FLOAT, max_size=5))
def test_double_array_validation_property(spec: specs.ParamSpec, value: list[float]) -> None:
    """Accepted exactly when it has `length` elements, each finite and in range."""
    assert spec.minimum is not None and spec.maximum is not None
    inside = len(value) == spec.length and all(
        math.isfinite(v) and spec.minimum <= v <= spec.maximum for v in value)
    try:
        accepted = spec.validate(value) == tuple(value)
    except ParameterValueError as err:
        accepted = False
        assert str(err).startswith(f'{spec.name}: ') and '\n' not in str(err)
    assert accepted == inside


@pytest.mark.unit
@settings(max_examples=300, deadline=None)
@given(st.dictionaries(st.one_of(st.sampled_from(sorted(specs.CORE_SPECS)), st.text(max_size=10)),
                       VALUES, max_size=5))
def test_config_is_valid_or_refused_with_a_named_reason(overrides: dict[str, object]) -> None:
    """Any mapping gives a config whose every value is in range, or one ParameterValueError
    naming a parameter it set (or the partner of a cross-field check); never anything else."""
    try:
        config = SimConfig.from_params(overrides)
    except ParameterValueError as err:
        message = str(err)
        assert '\n' not in message
        assert err.name in overrides or err.name in CROSS_FIELD, message
        return
    for name, value in config.to_params().items():
        assert specs.CORE_SPECS[name].validate(value) == value
    assert SimConfig.from_params(config.to_params()) == config


@pytest.mark.unit
@settings(max_examples=200, deadline=None)
@given(st.sampled_from([s for s in specs.CORE_PARAMS if s.type is specs.ParamType.DOUBLE]),
       st.data())
def test_command_line_text_round_trips(spec: specs.ParamSpec, data: st.DataObject) -> None:
    value = data.draw(st.floats(spec.minimum, spec.maximum))
    assert spec.parse(repr(value)) == value


TREES = st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=3)
                     | st.dictionaries(st.text(max_size=6), inner, max_size=3), max_leaves=8)


@pytest.mark.unit
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(TREES, TREES.map(lambda t: {'/**': {'ros__parameters': t}}),
                 st.text(max_size=60)))
def test_any_params_file_is_loaded_or_refused_in_one_line(tree: object) -> None:
    text = tree if isinstance(tree, str) else yaml.safe_dump(tree)
    with tempfile.TemporaryDirectory() as directory:
        path = Path(directory) / 'p.yaml'
        path.write_text(text, encoding='utf-8')
        try:
            load_sim_config([path])
        except (ConfigError, ParameterValueError) as err:
            assert '\n' not in str(err), str(err)


@pytest.mark.unit
def test_yaml_tags_are_refused_not_executed(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    marker = tmp_path / MARKER_NAME
    tag = f'!!python/object/apply:os.system ["touch {marker}"]'
    sweep = tmp_path / 'sweep.yaml'
    sweep.write_text(f'sweep: evil\nmethod: {tag}\n')
    scenarios = tmp_path / 'scenarios.yaml'
    scenarios.write_text(f'/**/scenario_node:\n  ros__parameters:\n    scenario_names: {tag}\n')
    bag = tmp_path / 'bag'
    shutil.copytree(dock_bags.write_bag(tmp_path / 'src', dock_bags.messages(
        dock_bags.core_runs(0.05))), bag)
    (bag / 'metadata.yaml').write_text(f'rosbag2_bagfile_information: {tag}\n')
    for argv in (['sweep', str(sweep), '--out', str(tmp_path / 'sweep_out')],
                 ['simulate', '--scenarios', str(scenarios)],
                 ['analyze', str(bag), '--out', str(tmp_path / 'analysis')]):
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count('\n') == 1 and f'dock-sim {argv[0]}: error: ' in err, err
    assert not marker.exists()


@pytest.mark.unit
def test_publish_period_errors_in_full() -> None:
    """The whole message, both ways round: the parameter being set, its unit, the other
    parameter with its value and unit, three allowed values and the ratio found."""
    with pytest.raises(ParameterValueError) as step:
        publish_period_steps(0.0003, 1000.0, ('time_step',))
    assert str(step.value) == (
        'time_step: 0.0003 rejected; allowed: a publish period of a whole number of time '
        'steps, time_step = 1 / (n * publish_rate) for n = 1, 2, 3, ... (0.001, 0.0005, '
        '0.000333333, ... s at publish_rate 1000 Hz); 1 / (publish_rate * time_step) is 3.33333')
    with pytest.raises(ParameterValueError) as rate:
        publish_period_steps(0.001, 300.0)
    assert str(rate.value) == (
        'publish_rate: 300.0 rejected; allowed: a publish period of a whole number of time '
        'steps, publish_rate = 1 / (n * time_step) for n = 1, 2, 3, ... (1000, 500, 333.333, '
        '... Hz at time_step 0.001 s); 1 / (publish_rate * time_step) is 3.33333')


@pytest.mark.unit
def test_a_long_publish_period_is_whole_to_a_millionth_of_itself() -> None:
    # 1000 steps of 10 us: 999.9995 is whole to 1e-6 of 1000, 999.998 is not.
    assert publish_period_steps(1.0e-5, 1.0 / (999.9995 * 1.0e-5)) == 1000
    with pytest.raises(ParameterValueError, match='is 999.998'):
        publish_period_steps(1.0e-5, 1.0 / (999.998 * 1.0e-5))


@pytest.mark.unit
def test_a_publish_period_too_long_to_count_is_refused() -> None:
    # 1 / (publish_rate * time_step) overflows to inf: refused like any other, not an
    # OverflowError from round().
    with pytest.raises(ParameterValueError, match='is inf'):
        publish_period_steps(1.0e-160, 1.0e-150)


@pytest.mark.unit
def test_params_file_sections_lists_and_rclpy_names(tmp_path: Path) -> None:
    """Nested maps become dotted names and lists tuples; a section applies by its node
    name, bare or fully qualified; rclpy's own parameters are named apart."""
    path = tmp_path / 'params.yaml'
    path.write_text('/**:\n  ros__parameters:\n    use_sim_time: true\n'
                    '    chaser: {inertia: [1.0, 2.0, 3.0]}\n'
                    '/two_body/physics_node:\n  ros__parameters:\n    ring: {mass: 40.0}\n'
                    '    qos_overrides./clock.subscription.depth: 5\n'
                    'scenario_node:\n  ros__parameters:\n    duration: 3.0\n')
    assert load_params_file(path, 'physics_node') == {
        'use_sim_time': True, 'chaser.inertia': (1.0, 2.0, 3.0), 'ring.mass': 40.0,
        'qos_overrides./clock.subscription.depth': 5}
    assert load_params_file(path, 'scenario_node') == {
        'use_sim_time': True, 'chaser.inertia': (1.0, 2.0, 3.0), 'duration': 3.0}
    assert rclpy_parameters([path]) == ['qos_overrides./clock.subscription.depth',
                                        'use_sim_time']
    assert rclpy_parameters([path], 'scenario_node') == ['use_sim_time']


@pytest.mark.unit
def test_params_file_errors_in_full(tmp_path: Path) -> None:
    missing = tmp_path / 'missing.yaml'
    with pytest.raises(ConfigError) as info:
        load_params_file(missing, 'physics_node')
    assert str(info.value) == (f'{missing}: cannot read params file (No such file or '
                               'directory)')
    flat = tmp_path / 'flat.yaml'
    flat.write_text('physics_node:\n  ros__parameters: 3\n')
    with pytest.raises(ConfigError) as info:
        load_params_file(flat, 'physics_node')
    assert str(info.value) == f'{flat}: physics_node.ros__parameters is not a map'


@pytest.mark.unit
def test_scenario_list_errors_in_full() -> None:
    for values in ({}, {'scenario_names': 'table2_case1'}, {'scenario_names': []}):
        with pytest.raises(ConfigError) as info:
            parse_scenarios(values)
        assert str(info.value) == 'scenario_names is empty: nothing to run'
    with pytest.raises(ConfigError) as info:
        parse_scenarios({'scenario_names': ['a', 'b'], 'a.pitch_deg': 1.0})
    assert str(info.value) == "scenario 'b' is listed in scenario_names but has no parameters"
    with pytest.raises(ParameterValueError) as bad:
        parse_scenarios({'scenario_names': ['a'], 'a.pitch': 1.0})
    assert str(bad.value) == ('a.pitch: not a scenario parameter; allowed: '
                              + ', '.join(specs.SCENARIO_KEYS))
    # An explicit list wins over the file's.
    chosen = parse_scenarios({'scenario_names': ['a'], 'a.pitch_deg': 1.0,
                              'b.pitch_deg': 2.0}, names_override=('b',))
    assert [(s.name, s.as_dict()) for s in chosen] == [('b', {'pitch_deg': 2.0})]


@pytest.mark.unit
@pytest.mark.parametrize('overrides, message', [
    ({'ring.mass': 600.0, 'target.mass': 1000.0},
     'ring.mass: 600.0 rejected; allowed: below half of target.mass (500 kg), since '
     'target.mass includes the ring'),
    ({'ring.diameter': 1.2, 'ring.face_width': 0.7},
     'ring.face_width: 0.7 rejected; allowed: below the ring radius (0.6 m)'),
    ({'buffer.stroke_min': -0.2},
     'buffer.stroke_min: -0.2 rejected; allowed: above -0.14'),
    ({'petal.count': 3, 'petal.base_half_angle_deg': 31.0},
     'petal.base_half_angle_deg: 31.0 rejected; allowed: below 90/petal.count (30 deg), so '
     'that the two rings\' petals interleave'),
    ({'petal.base_half_angle_deg': 10.0, 'petal.tip_half_angle_deg': 20.0},
     'petal.tip_half_angle_deg: 20.0 rejected; allowed: at most petal.base_half_angle_deg '
     '(10 deg)'),
    ({'petal.height': 1.0, 'petal.inclination_deg': 60.0},
     'petal.height: 1.0 rejected; allowed: below '),
    ({'time_step': 0.002, 'duration': 0.001},
     'duration: 0.001 rejected; allowed: at least time_step (0.002 s)'),
])
def test_cross_field_errors_in_full(overrides: dict[str, object], message: str) -> None:
    """Each check across parameters names the one it rejects, its value and the limit the
    others set (the stroke and petal limits begin as shown; their numbers follow)."""
    with pytest.raises(ParameterValueError) as err:
        SimConfig.from_params(overrides)
    assert str(err.value).startswith(message), str(err.value)
    assert err.value.name == message.split(':')[0]
