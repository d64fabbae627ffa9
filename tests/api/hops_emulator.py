"""An emulator of McNeel's Hops component (Grasshopper), as it talks to a server on the wire.

It reproduces what the real client sends and how it reads the answers, rule by rule, from
the client's source: github.com/mcneel/compute.rhino3d at commit b826c511 (2024-10-11),
``src/hops/*.cs`` and ``src/compute.geometry/IO/Schema.cs``. The rules, and where each comes
from (class.member in that file):

Setting a component's Path (HopsComponent.RemoteDefinitionLocation setter ->
RemoteDefinition.Create, HopsComponent.DefineInputsAndOutputs):

1. RemoteDefinition.cs, GetPathType(path): GET the path with the shared static HttpClient
   (no API key; .NET's default 100 s timeout). A connection failure, or an answer without a
   Content-Type header (``Content.Headers.ContentType.MediaType`` on null, caught), makes the
   path a NonresponsiveUrl: "Unable to connect to server". A media type containing "json"
   makes it a Server, whatever the status; anything else a GrasshopperDefinition (which Hops
   would send to a local Rhino.Compute's /io: not emulated, :class:`NotEmulated`).
2. RemoteDefinition.cs, GetRemoteDescription(): GET the path a second time. An empty body
   makes it an InvalidUrl: "Path appears valid, but to something that is not Hops related"
   (HopsComponent.DefineInputsAndOutputs). Any other body, whatever the status, is read as an
   IoResponseSchema (Schema.cs); a JSON body without ``Inputs`` or ``Outputs`` (a
   ``{"detail": "Not Found"}``) throws NullReferenceException at ``foreach (var input in
   responseSchema.Inputs)``: :class:`DotNetError`. Then the description's first error, if
   any, is shown and nothing else; its warnings are shown.
3. RemoteDefinition.cs, ParamFromIoResponseSchema / AccessFromInput; HopsComponent.cs,
   DefineInputsAndOutputs: an input per description entry, in order, keyed by ``Name``
   (``RH_IN:`` prefix dropped); access item when AtLeast = AtMost = 1, tree when both are -1
   or TreeAccess, list otherwise; Optional when AtLeast = 0; a ``Default`` becomes the
   parameter's persistent data in branch {0} when nothing is connected.

Inputs of a solve (RemoteDefinition.CreateSolveInput and its CollectDataHelper* helpers,
GetPathFromInputData; Schema.cs ResthopperObject):

4. One request per iteration of the component (GH's item / list matching, see
   :meth:`Component.iterations`). Each input is a ``{"ParamName", "InnerTree"}`` in the
   description's order. An item or list input goes in ONE branch: the path of its data in
   Grasshopper, ``Paths[DA.Iteration]`` when the input has several branches, else its only
   path (``"{0}"``, ``"{0;2}"``: GH_Path.ToString). A tree input goes whole, one key per path.
   A list with fewer items than AtLeast (or more than AtMost) adds a warning and the
   iteration is not sent (HopsComponent.SolveInstance returns on warnings).
5. Each item is ``{"type": runtime type's FullName, "data": JsonConvert.SerializeObject(value)}``
   (ResthopperObject(object)): a number is ``System.Double`` with Json.NET's double text
   (``"0.1"``, ``"90.0"``, ``"1E-05"``: :func:`dotnet_double`); text ``System.String``, a JSON
   string; a Boolean ``System.Boolean``, ``"true"``; a point ``Rhino.Geometry.Point3d``,
   ``{"X":1.0,"Y":2.0,"Z":0.0}`` (Point3d's ISerializable fields); a curve, surface or Brep
   ``Rhino.Geometry.<class>``, its ``ToJSON`` (``{"version","archive3dm","opennurbs","data"}``;
   rhino3dm's ``Encode()`` here).
6. The request text is ``JsonConvert.SerializeObject(schema)`` (Schema.cs): compact, the
   properties in declaration order: ``absolutetolerance`` and ``angletolerance`` (left out
   when 0), ``modelunits``, ``dataversion`` 7, ``algo`` null, ``pointer``, ``cachesolve`` (the
   component's "Cache On Server", on by default), ``recursionlevel`` (left out when 0),
   ``values``, ``warnings`` [], ``errors`` []. The pointer is the path's AbsolutePath without
   its leading "/" (``"hops/morph"``) (RemoteDefinition.CreateSolveInput, end).

A solve (RemoteDefinition.Solve; MemoryCache.cs; SolveData.cs, SolveIterationQueue.cs):

7. The URL is ``"http://" + new Uri(path).Authority + "/solve"``: the server's root, plain
   http, the path's host and port, whatever the path.
8. Memory cache (component option "Cache In Memory", on by default): before any HTTP call,
   the exact request text is looked up in a process-wide cache (no expiry); a hit is the
   answer. An answer is stored only when its status is 200 (and the definition is not
   rebuilt). "Clear Hops Memory Cache" in the settings empties it (:meth:`Hops.clear_cache`).
9. POST with ``Content-Type: application/json; charset=utf-8``, ``RhinoComputeKey: <key>``
   when the settings have an API key, and the settings' timeout (HTTPTimeout, 100 s by
   default). Iterations are sent at most MaxConcurrentRequests (4) at a time.
10. The body is read as a Schema (SafeSchemaDeserialize: None if it is not one). A 408 is
   shown as "Request timeout: <path>". A 500 whose body is not a Schema throws
   NullReferenceException (``schema.Errors`` on null), and so does any body that is not a
   Schema (``schema.Values``). A 500 whose first error is "Bad inputs", or an answer with a
   number of ``values`` other than the number of outputs, makes Hops fetch the description
   again (a third GET). Otherwise the answer is used, whatever its status.

Outputs (RemoteDefinition.SetComponentOutputs, GooFromResthopperObject):

11. Each ``values`` tree goes to the output of its ParamName (the first output if none has
   that name). A branch key ``{a;b}`` is the output path, except when the tree has one
   branch and no input has several branches: then its last element is replaced by the
   iteration number. A tree with exactly one item is set with DA.SetData: Grasshopper puts
   it in the iteration's own branch (the branch of the input with the most branches), not at
   its key. Errors are shown as errors, warnings as warnings, after the values are set.
12. Item text: ``data`` with the double quotes at both ends trimmed. ``System.Double`` is read
   with ``double.Parse`` in the user's culture (:func:`dotnet_parse_double`; "de-DE" reads
   ``"0.5"`` as 5 and does not know ``"NaN"``); ``System.String`` keeps JSON escapes as they
   are (only text that starts with "{" and contains a backslash is unescaped);
   ``System.Boolean`` with bool.Parse; points and vectors from ``{"X","Y","Z"}``; geometry with
   ``CommonObject.FromJSON`` (rhino3dm's ``Decode`` here). Anything else throws "unable to
   convert resthopper data". An exception while solving is shown as "Solution exception:".

Function Manager (HopsComponent.GenerateFunctionPathMenu, HopsFunctionMgr.SeekFunctionMenuDirs,
FunctionPathInfo.cs UriFunctionPathInfo.BuildMenus, FunctionMgr_Schema):

13. GET the source URL (no API key); read a JSON array of FunctionMgr_Schema (any failure,
   or an empty array: no menu). If the first entry has a ``Uri``, each entry's Uri is split at
   "/" into sub-menus and a leaf whose URL is the source (trailing "/" trimmed) + the Uri;
   else "/" + Name. The root path ``/`` of a server is never asked for.

Not emulated: Grasshopper definitions and GUIDs as paths, the local Rhino.Compute, the
asynchronous mode, internalized definitions.
"""

from __future__ import annotations

import concurrent.futures
import http.client
import json
import math
import re
import urllib.parse
from dataclasses import dataclass
from decimal import Decimal
from typing import Any, Callable

__all__ = ["CULTURES", "Component", "DotNetError", "Exchange", "Hops", "HttpResponse",
           "NotEmulated", "Solution", "dotnet_double", "dotnet_json", "dotnet_parse_double",
           "format_path", "http_transport", "parse_schema"]

INT32_MAX = 2147483647
UNABLE_TO_CONNECT = "Unable to connect to server"
NOT_HOPS_RELATED = "Path appears valid, but to something that is not Hops related"


class DotNetError(Exception):
    """An exception the real client throws (and does not catch): ``type_name`` is .NET's."""

    def __init__(self, type_name: str, message: str):
        super().__init__(f"{type_name}: {message}")
        self.type_name = type_name
        self.message = message


class NotEmulated(Exception):
    """The client would do something this emulator does not reproduce."""


def _null_reference() -> DotNetError:
    return DotNetError("NullReferenceException",
                       "Object reference not set to an instance of an object.")


# -- .NET text formats -------------------------------------------------------------------------

#: Number symbols of the cultures emulated (.NET Framework 4.8 / Windows NLS data, Rhino 7).
CULTURES = {
    "invariant": {"decimal": ".", "group": ",", "nan": "NaN", "+inf": "Infinity",
                  "-inf": "-Infinity"},
    "en-US": {"decimal": ".", "group": ",", "nan": "NaN", "+inf": "Infinity",
              "-inf": "-Infinity"},
    "de-DE": {"decimal": ",", "group": ".", "nan": "n. def.", "+inf": "+unendlich",
              "-inf": "-unendlich"},
}


def dotnet_double(x: float) -> str:
    """Json.NET's text of a double (``double.ToString("R", InvariantCulture)``, shortest
    round trip as in .NET Core 3.0+, then ".0" when there is no "." or exponent): ``0.1``,
    ``90.0``, ``1E-05``, ``1E+15``, ``100000000000000.0``."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError("Json.NET writes NaN and infinities as strings; Hops never sends one")
    if x == 0.0:
        return "-0.0" if math.copysign(1.0, x) < 0 else "0.0"
    sign, digits, exp = Decimal(repr(x)).as_tuple()
    assert isinstance(exp, int)
    ds = "".join(map(str, digits)).lstrip("0")
    stripped = ds.rstrip("0")
    exp += len(ds) - len(stripped)
    sci = exp + len(stripped) - 1  # the exponent in scientific notation
    neg = "-" if sign else ""
    if -5 < sci < 15:  # fixed-point ("R" / "G" rule)
        if exp >= 0:
            text = stripped + "0" * exp
        elif -exp < len(stripped):
            text = stripped[:exp] + "." + stripped[exp:]
        else:
            text = "0." + "0" * (-exp - len(stripped)) + stripped
        return neg + text + ("" if "." in text else ".0")
    mant = stripped[0] + ("." + stripped[1:] if len(stripped) > 1 else "")
    return f"{neg}{mant}E{'+' if sci >= 0 else '-'}{abs(sci):02d}"


_JSON_NET_EXTRA_ESCAPES = {"\u0085": "\\u0085", "\u2028": "\\u2028", "\u2029": "\\u2029"}


def _json_string(s: str) -> str:
    text = json.dumps(s, ensure_ascii=False)
    for ch, esc in _JSON_NET_EXTRA_ESCAPES.items():
        text = text.replace(ch, esc)
    return text


def dotnet_json(value: Any) -> str:
    """``JsonConvert.SerializeObject(value)`` with Formatting.None: compact, dict order kept,
    doubles as :func:`dotnet_double`, strings escaped as Json.NET's default does."""
    if value is None:
        return "null"
    if value is True:
        return "true"
    if value is False:
        return "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return dotnet_double(value)
    if isinstance(value, str):
        return _json_string(value)
    if isinstance(value, dict):
        return "{" + ",".join(f"{_json_string(str(k))}:{dotnet_json(v)}"
                              for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(dotnet_json(v) for v in value) + "]"
    raise TypeError(f"not serializable: {type(value).__name__}")


def dotnet_parse_double(text: str, culture: str = "invariant") -> float:
    """``double.Parse(text)`` in ``culture`` (NumberStyles.Float | AllowThousands): the
    culture's decimal separator, group separators in the integer part (ignored), an
    exponent, and the culture's NaN / infinity symbols; else FormatException."""
    c = CULTURES[culture]
    s = text.strip()
    if s == c["nan"]:
        return math.nan
    if s == c["+inf"]:
        return math.inf
    if s == c["-inf"]:
        return -math.inf
    m = re.fullmatch(r"([+-]?)([0-9" + re.escape(c["group"]) + r"]*)(?:" + re.escape(c["decimal"])
                     + r"([0-9]*))?(?:[eE]([+-]?[0-9]+))?", s)
    if m is None or not re.search(r"[0-9]", (m.group(2) or "") + (m.group(3) or "")) \
            or (m.group(2) or "").startswith(c["group"]):
        raise DotNetError("FormatException", "Input string was not in a correct format.")
    digits = (m.group(2) or "").replace(c["group"], "") or "0"
    return float(f"{m.group(1)}{digits}.{m.group(3) or '0'}e{m.group(4) or '0'}")


def _parse_bool(text: str) -> bool:
    s = text.strip().lower()
    if s in ("true", "false"):
        return s == "true"
    raise DotNetError("FormatException", "String was not recognized as a valid Boolean.")


def _regex_unescape(s: str) -> str:
    """System.Text.RegularExpressions.Regex.Unescape (the escapes JSON uses)."""
    def sub(m):
        e = m.group(1)
        if e[0] == "u":
            return chr(int(e[1:], 16))
        return {"n": "\n", "t": "\t", "r": "\r", "f": "\f", "b": "\b"}.get(e, e)
    return re.sub(r"\\(u[0-9a-fA-F]{4}|.)", sub, s)


def format_path(path) -> str:
    """GH_Path.ToString(): ``(0, 2)`` -> ``"{0;2}"``."""
    return "{" + ";".join(str(int(i)) for i in path) + "}"


def _parse_path(key) -> tuple:
    if isinstance(key, tuple):
        return tuple(int(i) for i in key)
    if isinstance(key, int):
        return (key,)
    text = str(key).strip().strip("{}")
    return tuple(int(t) for t in text.split(";") if t.strip())


# -- HTTP --------------------------------------------------------------------------------------


@dataclass
class HttpResponse:
    status: int
    headers: dict[str, str]  # lower-case names
    body: bytes

    @property
    def text(self) -> str:
        return self.body.decode("utf-8", "replace")


@dataclass
class Exchange:
    """One HTTP request the client made, and its answer (or the failure)."""

    method: str
    url: str
    headers: dict[str, str]
    body: bytes | None
    response: HttpResponse | None = None
    error: str | None = None


Transport = Callable[[str, str, dict, "bytes | None", float], HttpResponse]


def http_transport(method: str, url: str, headers: dict, body: bytes | None,
                   timeout: float) -> HttpResponse:
    """HttpClient with its default handler: follows redirects (301/302/303 turn a POST into
    a GET); raises OSError / http.client.HTTPException on failures, TimeoutError."""
    for _ in range(50):  # HttpClientHandler.MaxAutomaticRedirections
        u = urllib.parse.urlsplit(url)
        cls = http.client.HTTPSConnection if u.scheme == "https" else http.client.HTTPConnection
        conn = cls(u.hostname or "", u.port, timeout=timeout)
        try:
            conn.request(method, (u.path or "/") + (f"?{u.query}" if u.query else ""),
                         body=body, headers=headers)
            r = conn.getresponse()
            data = r.read()
            resp = HttpResponse(r.status, {k.lower(): v for k, v in r.getheaders()}, data)
        finally:
            conn.close()
        if resp.status in (301, 302, 303, 307, 308) and "location" in resp.headers:
            url = urllib.parse.urljoin(url, resp.headers["location"])
            if resp.status in (301, 302, 303) and method == "POST":
                method, body = "GET", None
            continue
        return resp
    raise DotNetError("HttpRequestException", "Too many automatic redirections.")


def parse_schema(text: str) -> dict | None:
    """RemoteDefinition.SafeSchemaDeserialize: a Resthopper Schema, or None when the text is
    empty, not JSON or not a Schema. ``values``, ``errors`` and ``warnings`` default to [] when
    absent and are None when null (Json.NET sets a null)."""
    if not text.strip():
        return None
    try:
        data = json.loads(text)
    except ValueError:
        return None
    if not isinstance(data, dict):
        return None
    out = {"values": data.get("values", []), "errors": data.get("errors", []),
           "warnings": data.get("warnings", []), "pointer": data.get("pointer")}
    for key in ("errors", "warnings"):
        if out[key] is not None and not (isinstance(out[key], list)
                                         and all(isinstance(e, str) for e in out[key])):
            return None
    values = out["values"]
    if values is not None:
        if not isinstance(values, list):
            return None
        for v in values:
            if not isinstance(v, dict) or not isinstance(v.get("InnerTree", {}), dict):
                return None
            for items in v.get("InnerTree", {}).values():
                if not isinstance(items, list) or not all(isinstance(i, dict) for i in items):
                    return None
    return out


def _uri_parts(path: str) -> tuple[str, str]:
    """(Uri.Authority, Uri.AbsolutePath) of an http(s) URL: the port only when it is not the
    scheme's default."""
    u = urllib.parse.urlsplit(path)
    host = u.hostname or ""
    if ":" in host:
        host = f"[{host}]"
    default = {"http": 80, "https": 443}.get(u.scheme.lower())
    authority = host + (f":{u.port}" if u.port is not None and u.port != default else "")
    return authority, urllib.parse.quote(u.path or "/", safe="/%:@!$&'()*+,;=~")


# -- the client --------------------------------------------------------------------------------


class Hops:
    """One Grasshopper session with Hops: its settings (HopsAppSettings: API key, timeout,
    concurrent requests), its document (units, tolerances), the process-wide memory cache
    (MemoryCache) and every HTTP exchange it made (:attr:`exchanges`)."""

    def __init__(self, *, api_key: str = "", http_timeout: float = 100.0,
                 max_concurrent_requests: int = 4, culture: str = "invariant",
                 units: str = "Millimeters", absolute_tolerance: float = 0.001,
                 angle_tolerance: float = 1.0, transport: Transport = http_transport):
        self.api_key = api_key
        self.http_timeout = http_timeout
        self.max_concurrent_requests = max_concurrent_requests
        self.culture = culture
        self.units = units
        self.absolute_tolerance = absolute_tolerance
        self.angle_tolerance = angle_tolerance
        self.transport = transport
        self.cache: dict[str, dict] = {}
        self.exchanges: list[Exchange] = []

    def clear_cache(self) -> None:
        """The settings' "Clear Hops Memory Cache" button (MemoryCache.ClearCache)."""
        self.cache.clear()

    def http(self, method: str, url: str, headers: dict | None = None,
             body: bytes | None = None, timeout: float = 100.0) -> HttpResponse:
        ex = Exchange(method, url, dict(headers or {}), body)
        self.exchanges.append(ex)
        try:
            ex.response = self.transport(method, url, dict(headers or {}), body, timeout)
        except TimeoutError as exc:
            ex.error = f"timeout: {exc}"
            raise DotNetError("TaskCanceledException", "A task was canceled.") from exc
        except (OSError, http.client.HTTPException) as exc:
            ex.error = f"{type(exc).__name__}: {exc}"
            raise DotNetError("HttpRequestException",
                              "An error occurred while sending the request.") from exc
        return ex.response

    def requests(self, method: str | None = None, path: str | None = None) -> list[Exchange]:
        """The exchanges so far, by method and URL path."""
        return [e for e in self.exchanges if (method is None or e.method == method)
                and (path is None or urllib.parse.urlsplit(e.url).path == path)]

    # Function Manager

    def available_functions(self, source: str) -> list[tuple[str, str]]:
        """The component's "Available Functions" menu for one Function Source: (menu label,
        with "/" between sub-menus; the URL the component's Path becomes)."""
        if not source.lower().startswith("http"):
            raise NotEmulated("folder sources")
        entries: list[tuple[str, str]] = []
        try:
            r = self.http("GET", source)
            text = r.text
            if not text:
                return []
            listing = json.loads(text)
            if not isinstance(listing, list) or not all(isinstance(o, dict) for o in listing):
                return []
            first = listing[0]
            root = source.rstrip("/")
            if first.get("Uri"):
                for obj in listing:
                    self._seek(entries, obj.get("Uri"), obj.get("Uri"), root, ())
            elif first.get("Name"):
                for obj in listing:
                    self._seek(entries, "/" + obj["Name"], "/" + obj["Name"], root, ())
        except Exception:  # GenerateFunctionPathMenu: catch (Exception) {}, no menu
            return []
        return entries

    def _seek(self, entries, uri, fullpath, root, menus) -> None:
        if not uri:
            return
        parts = uri.split("/", 1)
        rest = parts[1]  # IndexOutOfRange (caught: no menu) for a Uri without "/"
        if not rest:
            return
        if "/" in rest:
            sub, tail = rest.split("/", 1)
            self._seek(entries, "/" + tail, fullpath, root, menus + (sub,))
        else:
            full = fullpath if fullpath.startswith("/") else "/" + fullpath
            entries.append(("/".join(menus + (rest,)), root + full))

    def component(self, path: str | None = None, *, cache_in_memory: bool = True,
                  cache_on_server: bool = True) -> Component:
        """A Hops component on the canvas; with ``path``, its Path is set (two GETs)."""
        comp = Component(self, cache_in_memory=cache_in_memory, cache_on_server=cache_on_server)
        if path is not None:
            comp.set_path(path)
        return comp


@dataclass
class InputParam:
    name: str
    param_type: str
    access: str  # "item" | "list" | "tree"
    at_least: int
    at_most: int
    default: Any
    optional: bool
    schema: dict


@dataclass
class Solution:
    """What one solution of the component shows: output trees ({name: {path tuple: [items]}}),
    runtime messages (level, text) and how it got them."""

    outputs: dict[str, dict[tuple, list]]
    messages: list[tuple[str, str]]
    schemas: list[dict | None]  # the answer of each iteration sent (None: none)
    posts: int = 0  # HTTP solve requests made
    cache_hits: int = 0  # iterations answered from the memory cache

    @property
    def errors(self) -> list[str]:
        return [t for level, t in self.messages if level == "error"]

    @property
    def warnings(self) -> list[str]:
        return [t for level, t in self.messages if level == "warning"]

    def tree(self, name: str) -> dict[tuple, list]:
        return self.outputs.get(name, {})

    def values(self, name: str) -> list:
        """Every item of an output, branch after branch (in path order)."""
        tree = self.tree(name)
        return [v for p in sorted(tree) for v in tree[p]]


_KNOWN_PARAMS = {"arc", "boolean", "box", "brep", "circle", "colour", "complex", "culture",
                 "curve", "field", "generic", "geometry", "group", "guid", "integer",
                 "interval", "interval2d", "location", "line", "matrix", "mesh", "mesh face",
                 "meshparameters", "number", "plane", "point", "rectangle", "text", "path",
                 "subd", "surface", "time", "transform", "vector"}
_GEOMETRY_PARAMS = {"curve", "geometry", "brep", "surface", "mesh", "subd"}


class Component:
    """One Hops component: its Path, the inputs and outputs it built from the description,
    and its runtime messages (:attr:`messages`, as of the last action)."""

    def __init__(self, hops: Hops, cache_in_memory: bool = True, cache_on_server: bool = True):
        self.hops = hops
        self.cache_in_memory = cache_in_memory
        self.cache_on_server = cache_on_server
        self.path: str | None = None
        self.path_type: str | None = None
        self.description: dict | None = None
        self.inputs: list[InputParam] = []
        self.outputs: list[str] = []
        self.messages: list[tuple[str, str]] = []

    # -- the Path ---------------------------------------------------------------------------

    def set_path(self, path: str) -> None:
        """RemoteDefinitionLocation = path: the path type (GET), the description (GET), the
        parameters; runtime messages as DefineInputsAndOutputs adds them. A .NET exception
        the client does not catch is raised as :class:`DotNetError`."""
        self.path = path
        self.path_type = None
        self.messages = []
        self.inputs, self.outputs, self.description = [], [], None
        self._path_type()
        self._remote_description()
        if self.path_type == "NonresponsiveUrl":
            self._message("error", UNABLE_TO_CONNECT)
            return
        if self.path_type == "InvalidUrl":
            self._message("error", NOT_HOPS_RELATED)
            return
        desc = self.description or {}
        if desc.get("Errors"):
            self._message("error", str(desc["Errors"][0]))
            return
        for w in desc.get("Warnings") or []:
            self._message("warning", str(w))

    def _path_type(self) -> None:
        assert self.path is not None
        if re.fullmatch(r"[{(]?[0-9a-fA-F]{8}(-?[0-9a-fA-F]{4}){3}-?[0-9a-fA-F]{12}[})]?",
                        self.path.strip()):
            raise NotEmulated("component GUIDs as paths")
        if not self.path.lower().startswith("http"):
            raise NotEmulated("Grasshopper definitions as paths")
        try:
            r = self.hops.http("GET", self.path)
        except DotNetError:
            self.path_type = "NonresponsiveUrl"
            return
        ctype = r.headers.get("content-type")
        if ctype is None:  # ContentType.MediaType on null: NullReferenceException, caught
            self.path_type = "NonresponsiveUrl"
            return
        self.path_type = "Server" if "json" in ctype.split(";")[0].strip().lower() \
            else "GrasshopperDefinition"

    def _remote_description(self) -> None:
        if self.path_type == "NonresponsiveUrl":
            return
        if self.path_type != "Server":
            raise NotEmulated("a URL that is not JSON: Hops sends it to a local Rhino.Compute "
                              "(/io) as a Grasshopper definition to download")
        assert self.path is not None
        r = self.hops.http("GET", self.path)
        text = r.text
        if not text:
            self.path_type = "InvalidUrl"
            return
        try:
            desc = json.loads(text)
        except ValueError as exc:
            raise DotNetError("JsonReaderException", str(exc)) from None
        if desc is None:
            raise _null_reference()  # responseSchema.CacheKey on null
        if not isinstance(desc, dict):
            raise DotNetError("JsonSerializationException",
                              "Cannot deserialize the JSON into IoResponseSchema.")
        self.description = desc
        if desc.get("Inputs") is None or desc.get("Outputs") is None:
            raise _null_reference()  # foreach (var input in responseSchema.Inputs)
        self.inputs = []
        seen: dict[str, int] = {}
        for p in desc["Inputs"]:
            name = str(p.get("Name") or "")
            if name.startswith("RH_IN:"):
                name = name.split(":")[-1]
            ptype = str(p.get("ParamType") or "").lower()
            if ptype not in _KNOWN_PARAMS:  # ParamFromIoResponseSchema: null, no parameter
                continue
            at_least = p.get("AtLeast", 1)
            at_most = p.get("AtMost", INT32_MAX)
            if p.get("TreeAccess") or (at_least == -1 and at_most == -1):
                access = "tree"
            elif at_least == 1 and at_most == 1:
                access = "item"
            else:
                access = "list"
            ip = InputParam(name, ptype, access, at_least, at_most, p.get("Default"),
                            at_least == 0, p)
            if name in seen:
                self.inputs[seen[name]] = ip
            else:
                seen[name] = len(self.inputs)
                self.inputs.append(ip)
        self.outputs = []
        for p in desc["Outputs"]:
            name = str(p.get("Name") or "")
            if name.startswith("RH_OUT:"):
                name = name.split(":")[-1]
            if str(p.get("ParamType") or "").lower() in _KNOWN_PARAMS and name not in \
                    self.outputs:
                self.outputs.append(name)

    def _message(self, level: str, text: str) -> None:
        if (level, text) not in self.messages:  # GH shows a message once
            self.messages.append((level, text))

    # -- a solution -------------------------------------------------------------------------

    def _gh_tree(self, p: InputParam, data: dict) -> list[tuple[tuple, list]]:
        """The input's data as Grasshopper holds it: [(path, items)] in path order."""
        if p.name in data and data[p.name] is not None:
            v = data[p.name]
        elif p.default is not None:
            v = [p.default]
        else:
            return []
        if isinstance(v, dict):
            branches = [(_parse_path(k), list(items) if isinstance(items, (list, tuple))
                         else [items]) for k, items in v.items()]
            return sorted(branches)
        if isinstance(v, list):
            return [((0,), list(v))]
        return [((0,), [v])]

    def iterations(self, data: dict) -> list[dict]:
        """Grasshopper's iterations of the component for ``data``: item inputs take one item
        at a time, list inputs one branch at a time, branches and items matched by index (the
        last one repeated). Each: {"iteration", "branch", "items": {name: items},
        "paths": {name: path of its data}, "gh_path": the iteration's output branch}."""
        trees = {p.name: self._gh_tree(p, data) for p in self.inputs}
        flat = [p for p in self.inputs if p.access != "tree" and trees[p.name]]
        n_branches = max([len(trees[p.name]) for p in flat] or [1])
        dominant = max(flat, key=lambda p: len(trees[p.name]), default=None)
        out, k = [], 0
        for b in range(n_branches):
            branch = {p.name: trees[p.name][min(b, len(trees[p.name]) - 1)][1] for p in flat}
            n_items = max([len(branch[p.name]) for p in flat if p.access == "item"] or [1])
            gh_path = (trees[dominant.name][min(b, len(trees[dominant.name]) - 1)][0]
                       if dominant is not None else (0,))
            for i in range(n_items):
                items = {}
                for p in flat:
                    vals = branch[p.name]
                    items[p.name] = ([vals[min(i, len(vals) - 1)]] if vals else []) \
                        if p.access == "item" else vals
                out.append({"iteration": k, "branch": b, "items": items, "gh_path": gh_path,
                            "trees": trees})
                k += 1
        return out

    def _encode(self, p: InputParam, value) -> dict:
        """ResthopperObject(value) for a value of the input's parameter type."""
        t = p.param_type
        if t == "number":
            return {"type": "System.Double", "data": dotnet_double(float(value))}
        if t == "integer":
            return {"type": "System.Int32", "data": str(int(value))}
        if t == "text":
            return {"type": "System.String", "data": _json_string(str(value))}
        if t == "boolean":
            return {"type": "System.Boolean", "data": "true" if value else "false"}
        if t in ("point", "vector"):
            x, y, z = ((value.X, value.Y, value.Z) if hasattr(value, "X") else
                       tuple(value) + (0.0,) * (3 - len(value)))
            return {"type": "Rhino.Geometry." + ("Point3d" if t == "point" else "Vector3d"),
                    "data": dotnet_json({"X": float(x), "Y": float(y), "Z": float(z)})}
        if t in _GEOMETRY_PARAMS:
            return {"type": "Rhino.Geometry." + type(value).__name__,
                    "data": json.dumps(value.Encode(), separators=(",", ":"))}
        raise NotEmulated(f"inputs of type {p.param_type}")

    def request_for(self, it: dict) -> tuple[dict, list[str], list[str]]:
        """CreateSolveInput for one iteration: (schema, warnings, errors)."""
        assert self.path is not None
        warnings: list[str] = []
        errors: list[str] = []
        schema: dict[str, Any] = {}
        h = self.hops
        if h.absolute_tolerance:
            schema["absolutetolerance"] = float(h.absolute_tolerance)
        if h.angle_tolerance:
            schema["angletolerance"] = float(h.angle_tolerance)
        schema.update({"modelunits": h.units, "dataversion": 7, "algo": None, "pointer": None,
                       "cachesolve": self.cache_on_server})
        values = []
        for p in self.inputs:
            inner: dict[str, list] = {}
            tree = it["trees"][p.name]
            if p.access == "tree":
                for path, items in tree:
                    if items:
                        inner[format_path(path)] = [self._encode(p, v) for v in items]
            else:
                items = it["items"].get(p.name, [])
                if tree:
                    idx = it["iteration"] if len(tree) > 1 else 0
                    if idx >= len(tree):
                        raise DotNetError("ArgumentOutOfRangeException",
                                          "Index was out of range.")
                    key = format_path(tree[idx][0])
                    if items:
                        inner[key] = [self._encode(p, v) for v in items]
                if p.access == "list":
                    if len(items) < p.at_least:
                        warnings.append(f"{p.schema.get('Name')} requires at least "
                                        f"{p.at_least} items")
                    if len(items) > p.at_most:
                        warnings.append(f"{p.schema.get('Name')} requires at most "
                                        f"{p.at_most} items")
            values.append({"ParamName": p.schema.get("Name"), "InnerTree": inner})
        schema["values"] = values
        schema["warnings"] = []
        schema["errors"] = []
        schema["pointer"] = _uri_parts(self.path)[1][1:]
        return schema, warnings, errors

    def solve(self, data: dict | None = None, **kw) -> Solution:
        """One solution of the component with ``data`` ({input name: value, list, or tree
        {path: [items]}}; unconnected inputs take their Default): the requests, the answers
        and what the component then shows."""
        data = dict(data or {}, **kw)
        self.messages = []
        if self.path_type != "Server":
            raise NotEmulated(f"solving a component whose path is {self.path_type}")
        for p in self.inputs:
            if not p.optional and not self._gh_tree(p, data):
                self._message("warning", f"Input parameter {p.name} failed to collect data")
        if self.messages:
            return Solution({}, list(self.messages), [])
        its = self.iterations(data)
        sends: list[tuple[dict, dict]] = []
        for it in its:
            schema, warnings, errors = self.request_for(it)
            for w in warnings:
                self._message("warning", w)
            for e in errors:
                self._message("error", e)
            if not warnings and not errors:
                sends.append((it, schema))
        stats = {"posts": 0, "hits": 0}
        with concurrent.futures.ThreadPoolExecutor(self.hops.max_concurrent_requests) as pool:
            futures = [pool.submit(self._solve_one, schema, stats) for _, schema in sends]
            results, failure = [], None
            for f in futures:
                try:
                    results.append(f.result())
                except Exception as exc:  # the task's exception: the solution fails
                    failure = failure or exc
                    results.append(None)
        outputs: dict[str, dict[tuple, list]] = {name: {} for name in self.outputs}
        if failure is not None:
            self._message("error", f"Solution exception:{failure}")
            return Solution(outputs, list(self.messages), results, stats["posts"],
                            stats["hits"])
        has_tree_input = any(len(t) > 1 for t in (its[0]["trees"].values() if its else []))
        try:
            for (it, _), schema in zip(sends, results, strict=True):
                if schema is not None:
                    self._set_outputs(schema, it, outputs, has_tree_input)
        except DotNetError as exc:
            self._message("error", f"Solution exception:{exc.message}")
        return Solution(outputs, list(self.messages), results, stats["posts"], stats["hits"])

    def _solve_one(self, schema: dict, stats: dict) -> dict | None:
        """RemoteDefinition.Solve for one iteration."""
        assert self.path is not None
        h = self.hops
        authority, _ = _uri_parts(self.path)
        url = "http://" + authority + "/solve"
        text = dotnet_json(schema)
        if self.cache_in_memory and schema.get("algo") is None and text in h.cache:
            stats["hits"] += 1
            return h.cache[text]
        headers = {"Content-Type": "application/json; charset=utf-8"}
        if h.api_key:
            headers["RhinoComputeKey"] = h.api_key
        stats["posts"] += 1
        r = h.http("POST", url, headers, text.encode("utf-8"), h.http_timeout)
        answer = parse_schema(r.text)
        if r.status == 408:
            return {"values": [], "errors": [f"Request timeout: {self.path}"], "warnings": []}
        if r.status == 500:
            if answer is None or answer["errors"] is None:
                raise _null_reference()  # schema.Errors.Count on null
            rebuild = bool(answer["errors"]) and answer["errors"][0].lower() == "bad inputs"
        else:
            rebuild = False
        if answer is None or answer["values"] is None:
            raise _null_reference()  # schema.Values.Count on null
        if not rebuild and answer["values"] and len(answer["values"]) != len(self.outputs):
            rebuild = True
        if rebuild:
            self._remote_description()  # GetRemoteDescription(): the description again
        elif r.status == 200 and self.cache_in_memory and schema.get("algo") is None:
            h.cache[text] = answer
        return answer

    def _set_outputs(self, schema: dict, it: dict, outputs: dict, has_tree_input: bool) -> None:
        """SetComponentOutputs for one iteration's answer."""
        for dt in schema["values"]:
            name = str(dt.get("ParamName") or "")
            if name.startswith("RH_OUT:"):
                name = name.split(":")[-1]
            target = name if name in self.outputs else (self.outputs[0] if self.outputs
                                                        else name)
            inner = dt.get("InnerTree") or {}
            structure: dict[tuple, list] = {}
            last = None
            count = 0
            for key, items in inner.items():
                tokens = str(key).strip("{}").split(";")
                try:
                    if len(inner) == 1 and not has_tree_input:
                        elements = [int(t) for t in tokens[:-1] if t.strip()] + [it["iteration"]]
                    else:
                        elements = [int(t) for t in tokens if t.strip()]
                except ValueError:
                    raise DotNetError("FormatException",
                                      "Input string was not in a correct format.") from None
                branch = structure.setdefault(tuple(elements), [])
                for item in items:
                    last = self._goo(item)
                    branch.append(last)
                    count += 1
            out = outputs.setdefault(target, {})
            if count == 1:  # DA.SetData: the iteration's own branch
                out.setdefault(tuple(it["gh_path"]), []).append(last)
            else:
                for path, items in structure.items():
                    out.setdefault(path, []).extend(items)
        if schema["errors"] is None or schema["warnings"] is None:
            raise _null_reference()
        for e in schema["errors"]:
            self._message("error", e)
        for w in schema["warnings"]:
            self._message("warning", w)

    def _goo(self, item: dict):
        """GooFromResthopperObject: an answer's item -> what Grasshopper holds."""
        raw = item.get("data")
        if raw is None:
            raise _null_reference()  # obj.Data.Trim
        data = str(raw).strip('"')
        t = str(item.get("type") or "")
        if t == "System.Boolean":
            return _parse_bool(data)
        if t == "System.Double":
            return dotnet_parse_double(data, self.hops.culture)
        if t == "System.String":
            return _regex_unescape(data) if data.strip().startswith("{") and "\\" in data \
                else data
        if t == "System.Int32":
            try:
                return int(data.strip())
            except ValueError:
                raise DotNetError("FormatException",
                                  "Input string was not in a correct format.") from None
        if t in ("Rhino.Geometry.Point3d", "Rhino.Geometry.Vector3d"):
            d = json.loads(data)
            return (float(d["X"]), float(d["Y"]), float(d["Z"]))
        if t.startswith("Rhino.Geometry."):
            import rhino3dm

            try:
                obj = rhino3dm.CommonObject.Decode(json.loads(data))  # type: ignore[attr-defined]
            except Exception:
                obj = None
            if obj is not None:
                return obj
        raise DotNetError("Exception", "unable to convert resthopper data")
