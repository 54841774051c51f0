// A thin client for the BurrowLab REST API: JSON in and out, 4xx bodies raised as ApiError.

export class ApiError extends Error {
  constructor(status, detail) {
    super(typeof detail === "string" ? detail : `request failed (${status})`);
    this.status = status;
    this.detail = detail;
  }

  // {fieldName: message} from FastAPI's 422 detail list; the field is the last name in each loc.
  fieldErrors() {
    const errors = {};
    if (!Array.isArray(this.detail)) return errors;
    for (const item of this.detail) {
      const names = (item.loc || []).filter((part) => typeof part === "string" && part !== "body");
      const field = names.length ? names[names.length - 1] : "form";
      errors[field] = item.msg;
    }
    return errors;
  }
}

// The token lives in this tab's session storage: gone when the tab closes, never sent to another site.
const TOKEN_KEY = "burrowlab.token";
const unauthorizedListeners = [];

export const getToken = () => sessionStorage.getItem(TOKEN_KEY);
export function setToken(token) {
  if (token) sessionStorage.setItem(TOKEN_KEY, token);
  else sessionStorage.removeItem(TOKEN_KEY);
}
export const onUnauthorized = (listener) => unauthorizedListeners.push(listener);

// Links, iframes, EventSource and WebSocket cannot send headers: the server accepts the token as a GET parameter.
export function withToken(url) {
  const token = getToken();
  if (!token) return url;
  return `${url}${url.includes("?") ? "&" : "?"}access_token=${encodeURIComponent(token)}`;
}

export async function api(path, { method = "GET", body } = {}) {
  const headers = body === undefined ? {} : { "content-type": "application/json" };
  const token = getToken();
  if (token) headers.authorization = `Bearer ${token}`;
  const response = await fetch(path, {
    method,
    headers,
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  if (response.status === 204) return null;
  const data = await response.json().catch(() => null);
  if (response.status === 401) for (const listener of unauthorizedListeners) listener(data && data.detail);
  if (!response.ok) throw new ApiError(response.status, data && data.detail);
  return data;
}

export function el(tag, attributes = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attributes)) {
    if (value === undefined || value === null || value === false) continue;
    if (key.startsWith("on")) node.addEventListener(key.slice(2), value);
    else if (key === "testid") node.dataset.testid = value;
    else node.setAttribute(key, value === true ? "" : value);
  }
  for (const child of children.flat()) {
    if (child === null || child === undefined) continue;
    node.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return node;
}

export const fmt = (value, digits = 1) => (value === null || value === undefined ? "–" : Number(value).toFixed(digits));
