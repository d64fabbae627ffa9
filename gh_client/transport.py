"""HTTP transports for the Grasshopper client: urllib (everywhere) and .NET (IronPython).

A transport does one HTTP exchange and nothing else::

    response = transport.request(method, url, body=None, headers=None, timeout=30.0)

``body`` is text (the JSON document) or None; ``response`` is a :class:`Response` with the
integer ``status``, the ``headers`` (a dict with lower-case names) and the ``text`` of the
body. A transport returns every HTTP status, 4xx and 5xx included: turning statuses into
errors is the client's job (:mod:`gh_client.client`). It raises :class:`TransportError` only
when there is no HTTP answer at all: the server cannot be reached, the connection breaks,
or the timeout runs out.

Two implementations:

- :class:`UrllibTransport`: ``urllib.request`` (CPython 3) or ``urllib2`` (Python 2). The
  default everywhere except IronPython. Rhino 8's Script component (CPython 3) uses it.
- :class:`DotNetTransport`: ``System.Net.HttpWebRequest``. The default under IronPython
  (``sys.platform == "cli"``: Rhino 7's GhPython), whose ``urllib2`` lacks modern TLS and
  whose socket timeouts are unreliable. It switches TLS 1.2 on
  (``ServicePointManager.SecurityProtocol``) and sets both of .NET's timeouts: ``Timeout``
  (connecting and waiting for the response headers) and ``ReadWriteTimeout`` (each read or
  write on the streams). ``clr`` is imported only when a DotNetTransport is created, so this
  module imports on any Python; creating one outside .NET raises :class:`TransportError`.

:func:`default_transport` picks one at run time; ``Client(transport="urllib" | "dotnet")``
overrides the choice.

Standard library only; runs on IronPython 2.7 and CPython 3.9+.
"""

from __future__ import absolute_import, division, print_function

import socket
import sys

if sys.version_info[0] >= 3:  # CPython 3
    import urllib.request as _urlreq  # novm (version-guarded import)
    from urllib.error import HTTPError as _HTTPError  # novm
    from urllib.error import URLError as _URLError  # novm
else:  # Python 2 / IronPython 2.7
    import urllib2 as _urlreq  # novm (version-guarded import)
    from urllib2 import HTTPError as _HTTPError  # novm
    from urllib2 import URLError as _URLError  # novm

__all__ = [
    "DotNetTransport",
    "Response",
    "TransportError",
    "UrllibTransport",
    "default_transport",
    "is_ironpython",
    "make_transport",
]


def is_ironpython():
    """True under IronPython (Rhino 7 GhPython), where ``sys.platform == "cli"``."""
    return sys.platform == "cli"


class TransportError(Exception):
    """No HTTP answer: the server is unreachable, the connection broke, or it timed out.

    ``timeout`` is True when the time limit ran out.
    """

    def __init__(self, message, timeout=False):
        super(TransportError, self).__init__(message)
        self.message = message
        self.timeout = timeout


class Response(object):
    """One HTTP answer: ``status`` (int), ``headers`` (lower-case names), ``text`` (str)."""

    def __init__(self, status, headers, text):
        self.status = int(status)
        self.headers = dict((str(k).lower(), str(v)) for k, v in (headers or {}).items())
        self.text = text if text is not None else ""

    def header(self, name, default=None):
        return self.headers.get(name.lower(), default)

    def __repr__(self):
        return "Response(%d, %d chars)" % (self.status, len(self.text))


def _to_text(data):
    """Bytes (CPython 3) or str (Python 2) -> text, decoded as UTF-8."""
    if data is None:
        return ""
    if not isinstance(data, str):
        try:
            return data.decode("utf-8")
        except (AttributeError, UnicodeError):
            return data.decode("latin-1")
    return data


def _to_bytes(text):
    if text is None:
        return None
    if isinstance(text, bytes) and not isinstance(text, str):  # CPython 3 bytes
        return text
    try:
        return text.encode("utf-8")
    except UnicodeError:  # Python 2 byte string holding non-ASCII
        return text


def _header_items(headers):
    """Name/value pairs of a urllib header object (http.client.HTTPMessage or mimetools)."""
    if headers is None:
        return []
    try:
        return list(headers.items())
    except AttributeError:
        return [(k, headers.get(k)) for k in headers.keys()]


class UrllibTransport(object):
    """HTTP over ``urllib.request`` / ``urllib2``.

    Proxies come from the environment as usual (``HTTP_PROXY``, ``NO_PROXY``); a server on
    this machine (``localhost``/``127.0.0.1``) is reached directly.
    """

    name = "urllib"

    def __init__(self, opener=None):
        if opener is None:
            opener = _urlreq.build_opener()
        self._opener = opener

    def request(self, method, url, body=None, headers=None, timeout=30.0):
        data = _to_bytes(body)
        req = _urlreq.Request(url, data=data)
        for k, v in (headers or {}).items():
            req.add_header(k, v)
        # urllib2 has no method argument; typeshed forbids assigning to a method
        req.get_method = lambda: method  # type: ignore[method-assign]
        try:
            resp = self._opener.open(req, timeout=timeout)
        except _HTTPError as e:  # 4xx / 5xx: still an HTTP answer
            try:
                text = _to_text(e.read())
            except Exception:  # body unreadable: keep the status
                text = ""
            return Response(e.code, dict(_header_items(e.headers)), text)
        except _URLError as e:
            reason = getattr(e, "reason", e)
            is_timeout = isinstance(reason, socket.timeout) or "timed out" in str(reason)
            raise TransportError("cannot reach %s: %s" % (url, reason), timeout=is_timeout)
        except socket.timeout:
            raise TransportError("no answer from %s within %g s" % (url, timeout), timeout=True)
        except (socket.error, IOError, OSError) as e:
            raise TransportError("connection to %s failed: %s" % (url, e))
        try:
            text = _to_text(resp.read())
        except socket.timeout:
            raise TransportError(
                "the answer from %s stopped arriving (timeout %g s)" % (url, timeout),
                timeout=True,
            )
        except (socket.error, IOError, OSError) as e:
            raise TransportError("reading the answer from %s failed: %s" % (url, e))
        finally:
            try:
                resp.close()
            except Exception:
                pass
        status = getattr(resp, "status", None) or resp.getcode()
        return Response(status, dict(_header_items(resp.info())), text)


# -- .NET ------------------------------------------------------------------------------------


class _DotNet(object):
    """The .NET names the transport uses (``System.Net``, ``System.IO``, ``System.Text``)."""

    def __init__(self):
        try:
            import clr  # noqa: F401  (only present under IronPython / pythonnet)

            clr.AddReference("System")
            import System.IO
            import System.Net
            import System.Text
        except ImportError:
            raise TransportError(
                "the .NET transport needs IronPython (Rhino 7) or pythonnet; "
                "use the urllib transport here"
            )
        self.net = System.Net
        self.io = System.IO
        self.text = System.Text


def _enum_int(value):
    """An enum value (e.g. HttpStatusCode) as an int, under IronPython and pythonnet."""
    try:
        return int(value)
    except (TypeError, ValueError):
        return int(value.value__)


class DotNetTransport(object):
    """HTTP over ``System.Net.HttpWebRequest`` with TLS 1.2 and real timeouts.

    ``dotnet`` is for tests: an object with ``net``, ``io`` and ``text`` attributes standing
    for ``System.Net``, ``System.IO`` and ``System.Text``. Without it, ``clr`` is imported.
    """

    name = "dotnet"

    # Headers .NET refuses in ``Headers.Add``: they are properties of HttpWebRequest.
    _PROPERTY_HEADERS = {
        "content-type": "ContentType",
        "accept": "Accept",
        "user-agent": "UserAgent",
    }

    def __init__(self, dotnet=None):
        self._dn = dotnet if dotnet is not None else _DotNet()
        self._enable_tls12()

    def _enable_tls12(self):
        net = self._dn.net
        try:
            spm = net.ServicePointManager
            spm.SecurityProtocol = spm.SecurityProtocol | net.SecurityProtocolType.Tls12
        except Exception:  # pragma: no cover - old framework: keep its default
            pass

    def build(self, method, url, body=None, headers=None, timeout=30.0):
        """The HttpWebRequest for one exchange, with its body written. Public for tests."""
        net, text = self._dn.net, self._dn.text
        req = net.WebRequest.Create(url)
        req.Method = method
        ms = int(max(1.0, float(timeout) * 1000.0))
        req.Timeout = ms  # connect + response headers
        req.ReadWriteTimeout = ms  # every stream read / write
        for k, v in (headers or {}).items():
            prop = self._PROPERTY_HEADERS.get(k.lower())
            if prop is not None:
                setattr(req, prop, v)
            else:
                req.Headers.Add(k, v)
        if body is not None:
            data = text.Encoding.UTF8.GetBytes(_to_text(body))
            req.ContentLength = data.Length
            stream = req.GetRequestStream()
            try:
                stream.Write(data, 0, data.Length)
            finally:
                stream.Close()
        return req

    def _read(self, resp):
        io, text = self._dn.io, self._dn.text
        try:
            status = _enum_int(resp.StatusCode)
            headers = {}
            for key in resp.Headers.AllKeys:
                headers[str(key)] = str(resp.Headers[key])
            reader = io.StreamReader(resp.GetResponseStream(), text.Encoding.UTF8)
            try:
                body = reader.ReadToEnd()
            finally:
                reader.Close()
        finally:
            resp.Close()
        return Response(status, headers, body)

    def request(self, method, url, body=None, headers=None, timeout=30.0):
        WebException = self._dn.net.WebException
        try:
            req = self.build(method, url, body, headers, timeout)
            return self._read(req.GetResponse())
        except WebException as e:
            resp = getattr(e, "Response", None)
            if resp is not None:  # an HTTP error status: still an answer
                return self._read(resp)
            status = str(getattr(e, "Status", ""))
            is_timeout = "Timeout" in status
            if is_timeout:
                raise TransportError(
                    "no answer from %s within %g s" % (url, timeout), timeout=True
                )
            raise TransportError("cannot reach %s: %s" % (url, getattr(e, "Message", e)))
        except (IOError, OSError) as e:  # System.IO.IOException: the stream broke
            raise TransportError("connection to %s failed: %s" % (url, e))


def make_transport(kind=None):
    """A transport: ``None``/``"auto"`` (by platform), ``"urllib"``, ``"dotnet"``, or an
    object with a ``request`` method (returned as is)."""
    if kind is None or kind == "auto":
        return default_transport()
    if hasattr(kind, "request"):
        return kind
    if kind == "urllib":
        return UrllibTransport()
    if kind == "dotnet":
        return DotNetTransport()
    raise ValueError("transport must be 'auto', 'urllib', 'dotnet' or a transport object")


def default_transport():
    """:class:`DotNetTransport` under IronPython, :class:`UrllibTransport` elsewhere."""
    if is_ironpython():
        return DotNetTransport()
    return UrllibTransport()
