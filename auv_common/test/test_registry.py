import sys
import textwrap
from dataclasses import dataclass

import pytest

from auv_common.core.registry import Registry


@dataclass(frozen=True)
class Entry:
    name: str


@pytest.fixture
def package(tmp_path, monkeypatch):
    """A package whose modules register entries in a registry of its base module."""
    root = tmp_path / 'fake_registry_pkg'
    root.mkdir()
    (root / '__init__.py').write_text('')
    (root / 'base.py').write_text(textwrap.dedent('''
        from dataclasses import dataclass
        from auv_common.core.registry import Registry
        REGISTRY = Registry('thing', 'fake_registry_pkg', ('second', 'first'),
                            not_entries=('base', 'helpers'))
    '''))
    (root / 'helpers.py').write_text('raise RuntimeError("a helper is never imported")\n')
    for module in ('first', 'second', 'zeta', 'extra'):
        (root / f'{module}.py').write_text(textwrap.dedent(f'''
            from .base import REGISTRY
            class {module.title()}:
                name = '{module}-entry'
            REGISTRY.register({module.title()}())
        '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield __import__('fake_registry_pkg.base').base.REGISTRY
    for name in [m for m in sys.modules if m.startswith('fake_registry_pkg')]:
        del sys.modules[name]


def test_discovery_imports_every_module_builtin_first(package):
    assert package.registered() == {}               # nothing before the first question
    assert package.names() == ('second-entry', 'first-entry', 'extra-entry', 'zeta-entry')
    assert [e.name for e in package.entries()] == list(package.names())
    assert package.get('zeta-entry').name == 'zeta-entry'


def test_unknown_name_lists_the_choices(package):
    with pytest.raises(ValueError, match='thing') as err:
        package.get('nope')
    assert 'second-entry' in str(err.value) and 'zeta-entry' in str(err.value)
    with pytest.raises(ValueError):
        package.get(3)                                  # not even a string


def test_a_second_entry_of_a_name_is_refused_the_same_one_is_not():
    registry: Registry[Entry] = Registry('thing', 'auv_common.core', ())
    one = Entry('a')
    assert registry.register(one) is one
    assert registry.register(one) is one                # importing a module twice
    with pytest.raises(ValueError, match="thing 'a' is registered already"):
        registry.register(Entry('a'))
    assert registry.registered() == {'a': one}
