"""The adapter to Pyomo's HiGHS interface (planner.model.pyomo_highs): each private piece it reads
works on the installed Pyomo, on a MILP small enough to know its optimum (x + 2 y, x + y >= 3.5,
x, y integer in [0, 5]: x = 4, y = 0, objective 4)."""

import pyomo
import pyomo.environ as pyo
import pytest

from planner.model import pyomo_highs


def tiny():
    m = pyo.ConcreteModel()
    m.x = pyo.Var(domain=pyo.Integers, bounds=(0, 5))
    m.y = pyo.Var(domain=pyo.Integers, bounds=(0, 5))
    m.c = pyo.Constraint(expr=m.x + m.y >= 3.5)
    m.obj = pyo.Objective(expr=m.x + 2 * m.y)
    return m


def test_the_installed_pyomo_is_one_the_adapter_names():
    lo, hi = (tuple(int(p) for p in v.split(".")) for v in pyomo_highs.SUPPORTED.split(" - "))
    assert lo <= tuple(pyomo.version.version_info[:2]) <= hi


def test_translate_columns_warm_start_run_and_read_back():
    m = tiny()
    opt = pyomo_highs.translate(m)
    highs = pyomo_highs.highs_of(opt)
    columns = {pyomo_highs.column_of(opt, m.x), pyomo_highs.column_of(opt, m.y)}
    assert columns == {0, 1} and highs.getNumCol() == 2
    m.x.set_value(5)
    m.y.set_value(0)
    pyomo_highs.load_warm_start(opt)  # a feasible start (objective 5)
    highs.setOptionValue("output_flag", False)
    highs.run()
    res = pyomo_highs.read_back(opt)
    assert pyomo_highs.has_solution_values(opt)
    assert res.best_feasible_objective == pytest.approx(4.0)
    res.solution_loader.load_vars()
    assert (m.x.value, m.y.value) == (pytest.approx(4.0), pytest.approx(0.0))
    # a constraint added after the translation reaches HiGHS: y >= 1 moves the optimum to x = 3, y = 1
    m.extra = pyo.Constraint(expr=m.y >= 1)
    pyomo_highs.add_constraints(opt, [m.extra])
    highs.run()
    assert pyomo_highs.read_back(opt).best_feasible_objective == pytest.approx(5.0)


def test_an_interface_without_what_the_adapter_reads_is_named(monkeypatch):
    monkeypatch.setattr(pyomo_highs, "_ATTRIBUTES", pyomo_highs._ATTRIBUTES + ("_no_such_thing",))
    with pytest.raises(pyomo_highs.PyomoInterfaceError, match=f"Pyomo {pyomo.version.version}.*_no_such_thing"):
        pyomo_highs.translate(tiny())
