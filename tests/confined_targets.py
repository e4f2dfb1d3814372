"""Functions the confined child runs in the tests of common/confined.py: each misbehaves as a hostile
file makes a reader misbehave."""


def spin(data: bytes) -> dict:
    while True:  # a reader that never ends
        pass


def hog(data: bytes) -> dict:
    blocks = []
    while True:  # a reader that unpacks without end
        blocks.append(bytearray(64 * 2**20))


def echo(data: bytes, **arguments) -> dict:
    print("noise on stdout that is not the answer")
    return {"length": len(data), "arguments": arguments}
