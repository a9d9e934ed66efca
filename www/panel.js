// Builds the side panel from the settings object (settings.js) and reads its values back. Elements only: the page's
// code (main.js) attaches the behaviour by id.
import { PANEL, FIGURES } from './settings.js';

function element(tag, attrs = {}, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'testid') e.dataset.testid = v;
    else if (k === 'className') e.className = v;
    else e.setAttribute(k, v === true ? '' : String(v));
  }
  if (text !== undefined) e.textContent = text;
  return e;
}

function label(item) {
  const span = element('span', { className: 'label' });
  if (item.labelHtml) span.innerHTML = item.labelHtml; // trusted: written in settings.js
  else span.textContent = item.label;
  return span;
}

function control(item) {
  const common = { id: item.id, testid: item.testid, title: item.title };
  switch (item.kind) {
    case 'select': {
      const wrap = element('label', { className: 'field' });
      wrap.append(label(item));
      const s = element('select', common);
      for (const [value, text] of item.options || []) s.append(element('option', { value }, text));
      if (item.value !== undefined) s.value = item.value;
      wrap.append(s);
      return wrap;
    }
    case 'file': {
      const wrap = element('label', { className: 'field' });
      wrap.append(label(item), element('input', { ...common, type: 'file', accept: item.accept }));
      return wrap;
    }
    case 'number': {
      const wrap = element('label', { className: 'field' });
      wrap.append(label(item), element('input', { ...common, type: 'number', value: item.value, min: item.min, max: item.max, step: item.step }));
      return wrap;
    }
    case 'checkbox': {
      const wrap = element('label', { className: 'check', title: item.title });
      const box = element('input', { ...common, type: 'checkbox' });
      box.checked = Boolean(item.checked);
      wrap.append(box, label(item));
      return wrap;
    }
    case 'range': {
      const wrap = element('label', { className: 'field range', title: item.title });
      const value = element('span', { id: `${item.id}-value`, className: 'value' }, `${item.value}${item.unit ? ' ' + item.unit : ''}`);
      const head = element('span', { className: 'label-row' });
      head.append(label(item), value);
      wrap.append(head, element('input', { ...common, type: 'range', min: item.min, max: item.max, step: item.step, value: item.value }));
      return wrap;
    }
    case 'button':
      return element('button', { ...common, type: 'button', disabled: item.disabled }, item.label);
    case 'buttons': {
      const row = element('div', { className: 'buttons' });
      for (const b of item.items) row.append(control({ ...b, kind: 'button' }));
      return row;
    }
    case 'readout': {
      const dl = element('dl', { className: 'readout', title: item.title });
      const dt = element('dt');
      dt.append(label(item));
      dl.append(dt, element('dd', common, '–'));
      return dl;
    }
    case 'canvas':
      return element('canvas', { ...common, width: item.width, height: item.height, hidden: item.hidden, 'aria-label': item.label });
    case 'link':
      return element('input', { ...common, type: 'text', readonly: true, hidden: true, 'aria-label': 'share link' });
    case 'figures': {
      const grid = element('div', { className: 'figures', role: 'group', 'aria-label': "the paper's figures" });
      for (const f of FIGURES) {
        const b = element('button', { type: 'button', id: `view-${f.id}`, testid: `view-${f.id}`, title: f.text, 'aria-pressed': 'false' });
        b.append(element('strong', {}, f.title), element('span', {}, f.text));
        grid.append(b);
      }
      return grid;
    }
    case 'template': {
      const t = document.getElementById(item.id);
      return t ? t.content.cloneNode(true) : element('p', {}, '');
    }
    default:
      throw new Error(`panel: no item kind '${item.kind}'`);
  }
}

// Fills `container` with the panel's sections (collapsible <details>, open as settings.js says).
export function buildPanel(container) {
  for (const s of PANEL) {
    const d = element('details', { className: 'section', open: s.open, testid: `section-${s.section.toLowerCase().replace(/[^a-z]+/g, '-')}` });
    d.append(element('summary', {}, s.section));
    const body = element('div', { className: 'section-body' });
    for (const item of s.items) body.append(control(item));
    d.append(body);
    container.append(d);
  }
}

// The current value of every keyed control: { model, tets, solver, wa, initWa, surface, glyphs, …, clipAt }.
export function readSettings() {
  const out = {};
  const visit = (item) => {
    if (item.kind === 'buttons') return;
    if (!item.key) return;
    const e = document.getElementById(item.id);
    if (!e) return;
    if (item.kind === 'checkbox') out[item.key] = e.checked;
    else if (item.kind === 'number' || item.kind === 'range') out[item.key] = Number(e.value);
    else out[item.key] = e.value;
  };
  for (const s of PANEL) s.items.forEach(visit);
  return out;
}
