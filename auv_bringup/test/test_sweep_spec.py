"""auv-sweep's spec: what it accepts, what it refuses with the reason, and the runs it
gives (ids, options, seeds and argv the same every time, whatever the other runs are)."""
import pytest
import yaml

from auv_bringup.cli import offline_config, refusing_parser
from auv_bringup.sweep.spec import SpecError, auv_sim_options, load_spec, parse_spec

OPTIONS = auv_sim_options(refusing_parser())


def spec_of(text: str):
    return parse_spec(yaml.safe_load(text), OPTIONS)


SPEC = """
base: {duration: 60, plant: body, current: [0.1, -0.05, 0]}
grid: {gamma: [paper, recommended], mismatch: [0.8, 1.0, 1.2]}
samples:
  n: 4
  seed: 7
  vary:
    alpha0: {uniform: [0.25, 1.5]}
    noise-pose: {normal: [[0.01, 0.01, 0.0, 0.001], [0.002, 0.002, 0.0, 0.0]]}
    param: {choice: [{controller.k_d: [20, 20, 50, 10]}, 'controller.k_d=[10,10,25,5]']}
"""


def test_every_combination_times_n_runs_in_id_order():
    spec = spec_of(SPEC)
    runs = list(spec.runs())
    assert len(spec) == len(runs) == 2 * 3 * 4 and spec.grid_points == 6
    assert [r.id for r in runs] == list(range(24))
    # the grid's first option varies slowest, n samples per grid point
    assert [(r.options['gamma'], r.options['mismatch']) for r in runs[::4]] == [
        ('paper', 0.8), ('paper', 1.0), ('paper', 1.2), ('recommended', 0.8),
        ('recommended', 1.0), ('recommended', 1.2)]
    assert all(0.25 <= r.options['alpha0'] <= 1.5 for r in runs)
    assert len({r.options['alpha0'] for r in runs}) == 24
    assert [spec.run_at(i) for i in range(24)] == runs
    assert spec.factors == ['gamma', 'mismatch', 'alpha0', 'noise-pose', 'param']


def test_a_run_is_the_same_whatever_the_other_runs_and_options():
    runs = list(spec_of(SPEC).runs())
    again = list(spec_of(SPEC).runs())
    assert runs == again
    # another grid value and another drawn option change neither the draws of alpha0
    # of the same run id nor its seed
    other = spec_of(SPEC.replace('mismatch: [0.8, 1.0, 1.2]', 'mismatch: [0.9, 1.1, 1.3]')
                    .replace('    alpha0:', '    blend-time: {uniform: [0, 5]}\n    alpha0:'))
    for a, b in zip(runs, other.runs()):
        assert a.options['alpha0'] == b.options['alpha0']
        assert a.options['seed'] == b.options['seed']
    assert len({r.options['seed'] for r in runs}) == 24
    reseeded = spec_of(SPEC.replace('seed: 7', 'seed: 8'))
    assert all(a.options['alpha0'] != b.options['alpha0'] for a, b in zip(runs, reseeded.runs()))


def test_the_argv_is_auv_sims_and_reads_back_the_exact_values():
    run = spec_of(SPEC).run_at(5)
    argv = list(run.argv)
    assert argv[:6] == ['--duration', '60', '--plant', 'body', '--current', '0.1,-0.05,0']
    assert argv[argv.index('--alpha0') + 1] == repr(run.options['alpha0'])
    assert argv[-2:] == ['--seed', str(run.options['seed'])]
    assert argv.count('--param') == 1
    config = offline_config(argv)
    assert config.alpha0 == run.options['alpha0'] and config.current == (0.1, -0.05, 0.0)
    assert config.seed == run.options['seed']
    assert config.noise_pose_std == tuple(run.options['noise-pose'])
    assert config.overrides['controller']['k_d'] in ([20, 20, 50, 10], [10, 10, 25, 5])


def test_a_negative_value_is_attached_to_its_flag():
    run = spec_of('base: {plant: body, current: [-0.1, 0, 0], seed: 3}').run_at(0)
    assert run.argv == ('--plant', 'body', '--current=-0.1,0,0', '--seed', '3')
    assert offline_config(run.argv).current == (-0.1, 0.0, 0.0)


def test_transport_offline_may_be_said():
    assert spec_of('base: {transport: offline, seed: 1}').run_at(0).argv == (
        '--transport', 'offline', '--seed', '1')


def test_a_seed_the_spec_sets_is_kept_and_an_empty_spec_section_means_defaults():
    spec = spec_of('grid: {seed: [1, 2]}')
    assert [r.argv for r in spec.runs()] == [('--seed', '1'), ('--seed', '2')]
    assert len(spec_of('base: {duration: 10}')) == 1


@pytest.mark.parametrize('text,reason', [
    ('', 'the spec is empty'),
    ('[1, 2]', 'the spec: expected a mapping'),
    ('bases: {duration: 1}', 'unknown key bases'),
    ('base: {durations: 60}', 'auv-sim has no option --durations'),
    ('base: {noise_pose: [0, 0, 0, 0]}', 'did you mean noise-pose'),
    ('base: {transport: dds}', 'every run of a sweep is transport offline'),
    ('grid: {transport: [offline, dds]}', r'grid.transport\[1\]: every run of a sweep is'),
    ('grid: {bag: [a, b]}', 'applies to DDS runs only'),
    ('base: {summary: s.json}', 'keeps every summary'),
    ('base: {alpha0: 0.5}\ngrid: {alpha0: [0.5, 1]}', 'alpha0 is in both base and grid'),
    ('grid: {alpha0: 0.5}', 'grid.alpha0: expected a non-empty list'),
    ('grid: {alpha0: []}', 'grid.alpha0: expected a non-empty list'),
    ('base: {alpha0: .nan}', 'expected a finite number'),
    ('base: {current: [0.1, x, 0]}', r'base.current\[1\]: expected a number'),
    ('samples: {n: 0}', 'samples.n: expected a whole number >= 1'),
    ('samples: {n: 2.5}', 'samples.n: expected a whole number'),
    ('samples: {n: 2, seed: -1}', 'samples.seed: expected a whole number >= 0'),
    ('samples: {n: 2, count: 3}', 'unknown key count'),
    ('samples: {vary: {alpha0: {uniform: [0, 1]}}}', 'needs samples.n'),
    ('samples: {n: 2, vary: {alpha0: {beta: [0, 1]}}}', 'expected one of'),
    ('samples: {n: 2, vary: {alpha0: {uniform: [1, 0]}}}', 'lo must be <= hi'),
    ('samples: {n: 2, vary: {alpha0: {uniform: [0]}}}', r'expected \[lo, hi\]'),
    ('samples: {n: 2, vary: {alpha0: {normal: [1, -1]}}}', 'std must be >= 0'),
    ('samples: {n: 2, vary: {current: {uniform: [[0, 0, 0], [1, 1]]}}}', 'one length'),
    ('samples: {n: 2, vary: {seed: {uniform: [0, 9]}}}', 'whole numbers: vary it with choice'),
    ('samples: {n: 2, vary: {param: {normal: [0, 1]}}}', 'vary it with choice'),
    ('samples: {n: 2, vary: {gamma: {choice: []}}}', 'non-empty list'),
    ('base: {param: [3]}', 'NODE.NAME=VALUE strings or a mapping'),
])
def test_a_bad_spec_is_refused_with_the_reason(text, reason):
    with pytest.raises(SpecError, match=reason):
        spec_of(text)


def test_a_spec_file_that_is_missing_or_not_yaml_is_refused(tmp_path):
    with pytest.raises(SpecError, match='cannot read'):
        load_spec(tmp_path / 'none.yaml', refusing_parser())
    bad = tmp_path / 'bad.yaml'
    bad.write_text('base: {duration: [1\n')
    with pytest.raises(SpecError, match='is not YAML'):
        load_spec(bad, refusing_parser())
