"""`bearing-health bench [TOPIC ...]`: print benchmark figures (rates and ratios)."""

import importlib
import pkgutil

from bearing_health import benchmarks

NAME = 'bench'
HELP = ('print benchmark figures (rates, ratios, accuracies) for every topic, or for the topics '
        'named: ' + ', '.join(sorted(info.name for info in pkgutil.iter_modules(
            benchmarks.__path__) if not info.name.startswith('_'))))


def topic_modules():
    """Return the benchmark modules by name."""
    found = {}
    for info in pkgutil.iter_modules(benchmarks.__path__):
        if not info.name.startswith('_'):
            found[info.name] = importlib.import_module(f'{benchmarks.__name__}.{info.name}')
    return found


def add_arguments(parser):
    """Declare the options."""
    parser.add_argument('topics', nargs='*', help='topics to run (default: all)')
    parser.add_argument('--quick', action='store_true',
                        help='smaller grids and shorter runs, for a smoke test')
    parser.add_argument('--quiet', action='store_true', help='no progress bars')


def run(args):
    """Run the chosen benchmarks in name order."""
    modules = topic_modules()
    unknown = [topic for topic in args.topics if topic not in modules]
    if unknown:
        from bearing_health.errors import ParameterError
        raise ParameterError('topics', unknown, f'known topics: {", ".join(sorted(modules))}')
    for name in args.topics or sorted(modules):
        print(f'== bench {name} ==', flush=True)
        modules[name].run(args)
    return 0
