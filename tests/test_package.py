import underact as ua


def test_public_names_exist():
    for name in ua.__all__:
        assert hasattr(ua, name), name
