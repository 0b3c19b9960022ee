import pytest


@pytest.fixture(scope="session")
def op2x():
    from kickverify.robot import load_robot

    return load_robot("op2x")
