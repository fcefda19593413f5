"""Reading the files a user gives the harness: bounded in size, depth and alias expansion.

Every YAML (cards, campaign files) and JSON file (results, goldens, designs) the harness reads
goes through `read_capped` and `parse_yaml` or `read_json_file`, so a hostile file ends with
one line naming the file, never a traceback, a RecursionError or minutes of work:

- kind: a regular file (or a symlink to one); a FIFO, device, socket or folder is refused
  before it is read (`open_regular`: a FIFO opened without blocking, then checked), so
  none can hang or feed the harness;
- size: at most `MAX_YAML_BYTES` (1 MiB) for YAML, `MAX_JSON_BYTES` (64 MiB) for JSON,
  `MAX_CSV_BYTES` (16 MiB) for trace CSVs; only that much is ever read;
- nesting: at most `MAX_DEPTH` (32) levels of mappings/sequences (a card uses 5);
- YAML aliases: at most `MAX_YAML_NODES` (100,000) nodes once aliases are expanded, checked
  on the event stream before anything is built ("billion laughs" is refused in
  milliseconds);
- text: UTF-8; YAML is parsed with libyaml's C loader where PyYAML has it.

JSON files are checked against a pydantic model of their format when the caller gives one
(`read_json_file(path, what, model)`); the first problem is reported as ``field.path: msg``.
"""

from __future__ import annotations

import json
import os
import re
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any, BinaryIO

import yaml
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError

from harness.core.errors import HarnessError

MAX_YAML_BYTES = 1 << 20
MAX_JSON_BYTES = 64 << 20
MAX_CSV_BYTES = 16 << 20
MAX_DEPTH = 32
MAX_YAML_NODES = 100_000

SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

# pydantic config of every file format's models: unknown fields, type coercion and the
# non-finite floats NaN/inf (YAML's .nan, .inf) are errors.
FORMAT_CONFIG = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)
# A number with no physical range of its own (a gain, a distribution's parameter, a limit):
# finite and within +-MAX_MAGNITUDE, far beyond any sensible value and far from overflow.
MAX_MAGNITUDE = 1e6
Bounded = Annotated[float, Field(ge=-MAX_MAGNITUDE, le=MAX_MAGNITUDE)]

# Names that become file and folder names (RESULTS/<card id>/<controller>/): slugs of bounded
# length, so none is too long for the file system, hidden, a path or one of the reports' files
# (those all have a dot in their names: results.json, summary.md, ...).
NAME_MAX = 64


def _slug(kind: str, pattern: str, rule: str) -> Any:
    """A str type: `pattern`, at most NAME_MAX characters; a one-line message saying `rule`."""

    def check(value: str) -> str:
        if len(value) > NAME_MAX or not re.fullmatch(pattern, value):
            shown = value if len(value) <= 40 else value[:40] + "..."
            raise ValueError(f"{kind} {shown!r} ({len(value)} characters) is not a name: "
                             f"{rule}, at most {NAME_MAX} characters")
        return value

    return Annotated[str, AfterValidator(check),
                     Field(json_schema_extra={"pattern": pattern, "maxLength": NAME_MAX})]


CardId = _slug("card id", r"^[a-z0-9][a-z0-9_-]*$",
               "lower-case letters, digits, '-' and '_', starting with a letter or digit")
ControllerName = _slug("controller name", r"^[a-z][a-z0-9_]*$",
                       "lower-case letters, digits and '_', starting with a letter")
# A control law: an entry-point name (the shipped laws are entry points too) or ``module:factory``.
LAW_NAME_MAX = 200
LAW_NAME_PATTERN = r"^[A-Za-z_][A-Za-z0-9_.-]*(:[A-Za-z_][A-Za-z0-9_.]*)?$"


def check_law_name(name: str) -> str:
    """`name` if it is a well-formed control-law name (LAW_NAME_PATTERN, at most
    LAW_NAME_MAX characters), else a one-line HarnessError."""
    if len(name) > LAW_NAME_MAX or not re.fullmatch(LAW_NAME_PATTERN, name):
        shown = name if len(name) <= 60 else name[:60] + "..."
        raise HarnessError(f"bad control law name {shown!r} ({len(name)} characters): expected "
                           f"a registry or entry-point name or module:factory, at most "
                           f"{LAW_NAME_MAX} characters")
    return name


_KINDS = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"),
          (stat.S_ISDIR, "a folder"))


def _refuse_irregular(path: Path, what: str, mode: int) -> None:
    if not stat.S_ISREG(mode):
        kind = next((name for test, name in _KINDS if test(mode)), "a special file")
        raise HarnessError(f"{what} {path} is {kind}, not a regular file; refused")


def open_regular(path: str | Path, what: str) -> BinaryIO:
    """`path` opened for reading (binary) if it is a regular file (symlinks followed).

    A FIFO, device, socket or folder is a one-line HarnessError naming `what` and the
    kind, given before anything is read: the kind is checked by stat, then again on the
    opened descriptor (opened non-blocking, so a FIFO swapped in between cannot hang the
    open either). An unreadable or missing file is a one-line HarnessError too.
    """
    path = Path(path)
    try:
        _refuse_irregular(path, what, os.stat(path).st_mode)
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
    except OSError as exc:
        raise HarnessError(f"cannot read {what} {path}: {exc.strerror}") from None
    try:
        _refuse_irregular(path, what, os.fstat(fd).st_mode)
        os.set_blocking(fd, True)
    except BaseException:
        os.close(fd)
        raise
    return os.fdopen(fd, "rb")


def read_capped(path: str | Path, what: str, cap: int) -> bytes:
    """The bytes of the regular file `path` (at most `cap`; `open_regular`); HarnessError
    if unreadable, not a regular file or larger."""
    path = Path(path)
    try:
        with open_regular(path, what) as fh:
            raw = fh.read(cap + 1)
    except OSError as exc:
        raise HarnessError(f"cannot read {what} {path}: {exc.strerror}") from None
    if len(raw) > cap:
        raise HarnessError(f"{what} {path} is larger than the limit of {_size(cap)}")
    return raw


def decode_text(raw: bytes, path: str | Path, what: str) -> str:
    """`raw` as UTF-8 text; HarnessError naming the file if it is not."""
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise HarnessError(f"{what} {path} is not UTF-8 text (byte {exc.start})") from None


def _size(n: int) -> str:
    return f"{n >> 20} MiB" if n >= 1 << 20 else f"{n} bytes"


# ----- YAML ----------------------------------------------------------------------------------

class YamlLimitError(ValueError):
    """A YAML document over one of the caps; `line` is where (1-based) if known."""

    def __init__(self, message: str, line: int | None) -> None:
        super().__init__(message)
        self.line = line


def _events(text: str) -> Iterator[yaml.Event]:
    """The parser's events of `text`; PyYAML >= 6.0.4 has a nesting cap of its own (deeper
    than ours), reported here as ours so every PyYAML gives the same one-line refusal."""
    events = yaml.parse(text, Loader=SafeLoader)
    while True:
        try:
            event = next(events)
        except StopIteration:
            return
        except yaml.YAMLError as exc:
            if "maximum nesting depth" not in str(exc):
                raise
            mark = getattr(exc, "problem_mark", None)
            raise YamlLimitError(f"nested deeper than {MAX_DEPTH} levels",
                                 mark.line + 1 if mark else None) from None
        yield event


def check_yaml_shape(text: str) -> None:
    """Refuse `text` if it nests deeper than MAX_DEPTH or expands (aliases) to more than
    MAX_YAML_NODES nodes; one pass over the parser's events, nothing is built.

    YamlLimitError on a cap; yaml.YAMLError on a syntax error.
    """
    sizes: list[int] = [0]           # nodes so far in each open collection (expanded)
    anchors_open: list[str | None] = []
    anchored: dict[str, int] = {}    # anchor -> expanded size of its node
    for event in _events(text):
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            sizes.append(1)
            anchors_open.append(event.anchor)
            if len(anchors_open) > MAX_DEPTH:
                raise YamlLimitError(f"nested deeper than {MAX_DEPTH} levels",
                                     event.start_mark.line + 1)
            continue
        if isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            n = sizes.pop()
            anchor = anchors_open.pop()
            if anchor is not None:
                anchored[anchor] = n
        elif isinstance(event, yaml.ScalarEvent):
            n = 1
            if event.anchor is not None:
                anchored[event.anchor] = 1
        elif isinstance(event, yaml.AliasEvent):
            n = anchored.get(event.anchor, 1)
        else:
            continue
        sizes[-1] += n
        if sum(sizes) > MAX_YAML_NODES:
            raise YamlLimitError(f"more than {MAX_YAML_NODES:,} nodes with its aliases "
                                 f"expanded", event.start_mark.line + 1)


def parse_yaml(text: str) -> tuple[yaml.Node | None, Any]:
    """Composed node tree (for line numbers) and data of one YAML document, within the caps.

    YamlLimitError / yaml.YAMLError / ValueError (bad characters) on a bad document.
    """
    check_yaml_shape(text)
    loader = SafeLoader(text)
    try:
        node = loader.get_single_node()
        data = loader.construct_document(node) if node is not None else None
    finally:
        loader.dispose()
    return node, data


# ----- JSON ----------------------------------------------------------------------------------

def _depth(value: Any) -> int:
    """Nesting depth of plain JSON data (iterative: no recursion limit)."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        node, d = stack.pop()
        if isinstance(node, dict):
            node = list(node.values())
        if isinstance(node, list):
            deepest = max(deepest, d)
            if d > MAX_DEPTH:
                return d
            stack += [(v, d + 1) for v in node]
    return deepest


def _first_problem(exc: ValidationError) -> str:
    errors = exc.errors()
    err = errors[0]
    where = ".".join(str(p) for p in err["loc"])
    more = f" (+{len(errors) - 1} more)" if len(errors) > 1 else ""
    msg = err["msg"].removeprefix("Value error, ")
    return f"{where}: {msg}{more}" if where else f"{msg}{more}"


class _NonFinite(ValueError):
    pass


def _refuse(constant: str) -> float:
    raise _NonFinite(constant)


def parse_json(text: str, path: str | Path, what: str, non_finite: bool = False) -> Any:
    """Plain data of JSON `text` (from file `path`), within the depth cap; the non-standard
    tokens NaN and +-Infinity (which Python's json accepts) are refused unless `non_finite`."""
    try:
        data = json.loads(text, parse_constant=None if non_finite else _refuse)
    except json.JSONDecodeError as exc:
        raise HarnessError(f"{what} {path} is not JSON ({exc.msg}, line {exc.lineno})") from None
    except _NonFinite as exc:
        raise HarnessError(f"{what} {path} holds the non-finite number {exc}") from None
    except RecursionError:
        data = None
        depth = MAX_DEPTH + 1
    else:
        depth = _depth(data)
    if depth > MAX_DEPTH:
        raise HarnessError(f"{what} {path} is nested deeper than {MAX_DEPTH} levels")
    return data


def read_json_file(path: str | Path, what: str, model: type[BaseModel] | None = None,
                   non_finite: bool = False) -> Any:
    """The JSON in file `path` as plain data, checked against `model` if given.

    A missing/unreadable/oversized/non-UTF-8/non-JSON/too deep file, NaN or Infinity (unless
    `non_finite`), or one that does not fit `model`, is a one-line HarnessError naming `what`
    (e.g. "design") and the file.
    """
    text = decode_text(read_capped(path, what, MAX_JSON_BYTES), path, what)
    data = parse_json(text, path, what, non_finite)
    if model is not None:
        try:
            model.model_validate(data)
        except ValidationError as exc:
            raise HarnessError(f"{what} {path} is malformed: {_first_problem(exc)}") from None
    return data
