"""The module's names, exception hierarchy and docstrings."""

import phonate


def test_exceptions_derive_from_phonate_error():
    assert issubclass(phonate.GraphError, phonate.PhonateError)
    assert issubclass(phonate.SimulationError, phonate.PhonateError)
    assert issubclass(phonate.PhonateError, Exception)


def test_every_public_name_has_a_docstring():
    names = [phonate.Graph, phonate.Graph.load, phonate.Graph.from_str, phonate.Graph.run, phonate.Graph.ac, phonate.RunResult, phonate.sweep, phonate.nodes, phonate.PhonateError, phonate.GraphError, phonate.SimulationError]
    for n in names:
        assert n.__doc__ and len(n.__doc__) > 20, n
    assert "RunResult" in phonate.Graph.run.__doc__ and "t_s" in phonate.Graph.run.__doc__
