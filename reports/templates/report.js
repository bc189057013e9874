// The interactive report's tables and device toggles (report.html.j2 inlines this file).
// Each table gets a text filter and a select per label column listed in data-filters;
// a header click sorts by its column (numbers by value, "—" last); a source checkbox
// hides that device's rows, its setup column and its Figure 5.
"use strict";

const hiddenSources = new Set();

// The cell covering a logical column: cells with a colspan cover several.
function cellAt(row, index) {
  let position = 0;
  for (const cell of row.cells) {
    position += cell.colSpan;
    if (index < position) return cell;
  }
  return null;
}

// The leading number of a cell ("1054 (1.18)" -> 1054), or null.
function numberOf(text) {
  const match = /^-?\d+(\.\d+)?/.exec(text.trim());
  return match ? parseFloat(match[0]) : null;
}

function setUpTable(table) {
  const rows = Array.from(table.tBodies[0].rows);
  const bar = document.createElement("div");
  bar.className = "filters";
  const search = document.createElement("input");
  search.type = "search";
  search.placeholder = "filter rows (any text)";
  search.setAttribute("aria-label", "filter rows");
  bar.append(search);
  const selects = [];
  const headers = Array.from(table.tHead.rows[0].cells);
  for (const index of (table.dataset.filters || "").split(",").filter(Boolean).map(Number)) {
    const select = document.createElement("select");
    select.dataset.column = index;
    select.setAttribute("aria-label", headers[index].textContent);
    const values = [...new Set(rows.map(row => cellAt(row, index)?.textContent ?? ""))];
    select.append(new Option(`${headers[index].textContent}: all`, ""));
    for (const value of values) select.append(new Option(value, value));
    bar.append(select);
    selects.push(select);
  }
  const shown = document.createElement("span");
  shown.className = "shown";
  bar.append(shown);
  table.before(bar);

  table.applyFilters = () => {
    const words = search.value.toLowerCase().split(/\s+/).filter(Boolean);
    let count = 0;
    for (const row of rows) {
      const text = row.textContent.toLowerCase();
      const visible = words.every(word => text.includes(word))
        && selects.every(select => !select.value || cellAt(row, Number(select.dataset.column))?.textContent === select.value)
        && !hiddenSources.has(row.dataset.source);
      row.hidden = !visible;
      count += visible;
    }
    shown.textContent = `${count} of ${rows.length} rows`;
  };
  search.addEventListener("input", table.applyFilters);
  for (const select of selects) select.addEventListener("change", table.applyFilters);

  headers.forEach((header, index) => header.addEventListener("click", () => {
    const order = header.getAttribute("aria-sort") === "ascending" ? "descending" : "ascending";
    headers.forEach(other => other.removeAttribute("aria-sort"));
    header.setAttribute("aria-sort", order);
    const texts = rows.map(row => cellAt(row, index)?.textContent.trim() ?? "");
    const present = texts.filter(text => text && text !== "—" && !text.startsWith("— "));
    const numeric = present.length > 0 && present.every(text => numberOf(text) !== null);
    const sign = order === "ascending" ? 1 : -1;
    const keyed = rows.map((row, position) => ({ row, text: texts[position], position }));
    keyed.sort((a, b) => {
      const aNumber = numeric ? numberOf(a.text) : null, bNumber = numeric ? numberOf(b.text) : null;
      const aMissing = numeric ? aNumber === null : !a.text, bMissing = numeric ? bNumber === null : !b.text;
      if (aMissing || bMissing) return (aMissing - bMissing) || a.position - b.position;  // missing last
      const compared = numeric ? aNumber - bNumber : a.text.localeCompare(b.text, undefined, { numeric: true });
      return sign * compared || a.position - b.position;
    });
    table.tBodies[0].append(...keyed.map(item => item.row));
  }));
  table.applyFilters();
}

function applySources() {
  for (const element of document.querySelectorAll("th[data-source], td[data-source], .figure5-source")) {
    element.hidden = hiddenSources.has(element.dataset.source);
  }
  for (const table of document.querySelectorAll("table[data-filters]")) table.applyFilters();
}

document.querySelectorAll("table[data-filters]").forEach(setUpTable);
for (const toggle of document.querySelectorAll("[data-source-toggle]")) {
  toggle.addEventListener("change", () => {
    const source = toggle.dataset.sourceToggle;
    if (toggle.checked) hiddenSources.delete(source); else hiddenSources.add(source);
    applySources();
  });
}
