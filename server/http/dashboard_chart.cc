#include "server/http/dashboard_chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "render/heat_map.h"
#include "server/http/html.h"
#include "server/http/web_assets.h"

namespace magbrush::http {
namespace {

// Colour-blind safe series colours (Okabe and Ito 2008).
const char* const kColours[] = {"#0072b2", "#d55e00", "#009e73", "#cc79a7",
                                "#e69f00", "#56b4e9", "#000000", "#f0e442"};

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

std::string tick_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", std::abs(v) < 1e-12 ? 0.0 : v);
  return buf;
}

struct Range {
  double lo = INFINITY, hi = -INFINITY;
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  // Widened by 5 % each side, and to a unit interval around a single value.
  void pad() {
    if (!(lo <= hi)) lo = 0.0, hi = 1.0;
    if (hi - lo < 1e-12 * std::max(1.0, std::abs(lo))) {
      const double d = std::max(std::abs(lo) * 0.1, 1.0);
      lo -= d, hi += d;
    } else {
      const double d = 0.05 * (hi - lo);
      lo -= d, hi += d;
    }
  }
};

// The rules of dashboard.css whose selectors name svg.chart, with var(--name) replaced by the
// value :root gives it.
std::string chart_styles() {
  const std::string css(web_asset("dashboard.css").value_or(""));
  std::vector<std::pair<std::string, std::string>> vars;
  std::string rules;
  for (std::size_t at = 0; at < css.size();) {
    const std::size_t open = css.find('{', at), close = css.find('}', open);
    if (open == std::string::npos || close == std::string::npos) break;
    std::string selector = css.substr(at, open - at);
    const std::string body = css.substr(open + 1, close - open - 1);
    at = close + 1;
    if (selector.find(":root") != std::string::npos) {
      for (std::size_t v = body.find("--"); v != std::string::npos; v = body.find("--", v + 2)) {
        const std::size_t colon = body.find(':', v), semi = body.find(';', v);
        if (colon == std::string::npos || semi == std::string::npos) break;
        std::string value = body.substr(colon + 1, semi - colon - 1);
        value.erase(0, value.find_first_not_of(" \n"));
        vars.emplace_back("var(" + body.substr(v, colon - v) + ")", value);
      }
    } else if (selector.find("svg.chart") != std::string::npos) {
      std::string rule = selector.substr(selector.find_first_not_of(" \n")) + "{" + body + "}";
      for (const auto& [name, value] : vars) {
        for (auto p = rule.find(name); p != std::string::npos; p = rule.find(name, p))
          rule.replace(p, name.size(), value);
      }
      rules += rule + "\n";
    }
  }
  return rules;
}

}  // namespace

std::optional<LinearFit> fit_line(const std::vector<ChartPoint>& points) {
  const double n = double(points.size());
  if (points.size() < 2) return std::nullopt;
  double sx = 0, sy = 0;
  for (const auto& p : points) sx += p.x, sy += p.y;
  const double mx = sx / n, my = sy / n;
  double sxx = 0, sxy = 0, syy = 0;
  for (const auto& p : points) {
    sxx += (p.x - mx) * (p.x - mx);
    sxy += (p.x - mx) * (p.y - my);
    syy += (p.y - my) * (p.y - my);
  }
  if (!(sxx > 0)) return std::nullopt;
  LinearFit f;
  f.slope = sxy / sxx;
  f.intercept = my - f.slope * mx;
  // R^2 = 1 - SS_res / SS_tot; a constant y is fitted exactly.
  f.r2 = syy > 0 ? (sxy * sxy) / (sxx * syy) : 1.0;
  f.n = points.size();
  return f;
}

std::string chart_svg(const Chart& c) {
  const double left = 70, right = 16, top = 30, bottom = 48;
  const double legend_h = c.series.size() > 1 ? 18.0 * double(c.series.size()) : 0.0;
  const double w = c.width_px, h = c.height_px + legend_h;
  const double pw = w - left - right, ph = c.height_px - top - bottom;
  Range xr, yr;
  std::size_t count = 0;
  for (const auto& s : c.series) {
    for (const auto& p : s.points) {
      xr.add(p.x);
      yr.add(p.y - p.y_err);
      yr.add(p.y + p.y_err);
      ++count;
    }
  }
  for (const auto& [x, name] : c.x_names) xr.add(x);
  if (c.window_x) xr.add(c.window_x->first), xr.add(c.window_x->second);
  xr.pad();
  yr.pad();
  const auto px = [&](double x) { return left + pw * (x - xr.lo) / (xr.hi - xr.lo); };
  const auto py = [&](double y) { return top + ph * (1.0 - (y - yr.lo) / (yr.hi - yr.lo)); };

  std::string o = "<svg class=\"chart\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" + num(w) +
                  "\" height=\"" + num(h) + "\" viewBox=\"0 0 " + num(w) + " " + num(h) +
                  "\" role=\"img\" data-points=\"" + std::to_string(count) + "\"><title>" +
                  html::escape(c.title) + "</title>";
  o += "<text class=\"ct\" x=\"" + num(left + pw / 2) + "\" y=\"18\">" + html::escape(c.title) +
       "</text>";
  o += "<rect class=\"frame\" x=\"" + num(left) + "\" y=\"" + num(top) + "\" width=\"" + num(pw) +
       "\" height=\"" + num(ph) + "\"/>";
  if (c.window_x) {
    const double a = px(c.window_x->first), b = px(c.window_x->second);
    o += "<rect class=\"window\" x=\"" + num(std::min(a, b)) + "\" y=\"" + num(top) +
         "\" width=\"" + num(std::abs(b - a)) + "\" height=\"" + num(ph) +
         "\"><title>statistics window</title></rect>";
  }
  // Axes: ticks and labels.
  if (c.x_names.empty()) {
    for (double t : nice_ticks(xr.lo, xr.hi, 6)) {
      o += "<line class=\"tick\" x1=\"" + num(px(t)) + "\" y1=\"" + num(top + ph) + "\" x2=\"" +
           num(px(t)) + "\" y2=\"" + num(top + ph + 5) + "\"/><text class=\"tx\" x=\"" +
           num(px(t)) + "\" y=\"" + num(top + ph + 18) + "\">" + tick_text(t) + "</text>";
    }
  } else {
    for (const auto& [x, name] : c.x_names) {
      o += "<line class=\"tick\" x1=\"" + num(px(x)) + "\" y1=\"" + num(top + ph) + "\" x2=\"" +
           num(px(x)) + "\" y2=\"" + num(top + ph + 5) + "\"/><text class=\"tx\" x=\"" +
           num(px(x)) + "\" y=\"" + num(top + ph + 18) + "\">" + html::escape(name) + "</text>";
    }
  }
  for (double t : nice_ticks(yr.lo, yr.hi, 5)) {
    o += "<line class=\"grid\" x1=\"" + num(left) + "\" y1=\"" + num(py(t)) + "\" x2=\"" +
         num(left + pw) + "\" y2=\"" + num(py(t)) + "\"/><text class=\"ty\" x=\"" + num(left - 6) +
         "\" y=\"" + num(py(t) + 4) + "\">" + tick_text(t) + "</text>";
  }
  o += "<text class=\"xl\" x=\"" + num(left + pw / 2) + "\" y=\"" + num(top + ph + 38) + "\">" +
       html::escape(c.x_label) + "</text>";
  o += "<text class=\"yl\" transform=\"translate(14 " + num(top + ph / 2) + ") rotate(-90)\">" +
       html::escape(c.y_label) + "</text>";
  if (count == 0) {
    o += "<text class=\"nodata\" x=\"" + num(left + pw / 2) + "\" y=\"" + num(top + ph / 2) +
         "\">no data</text>";
  }
  if (c.fit) {
    const LinearFit& f = *c.fit;
    o += "<line class=\"fit\" x1=\"" + num(px(xr.lo)) + "\" y1=\"" +
         num(py(f.slope * xr.lo + f.intercept)) + "\" x2=\"" + num(px(xr.hi)) + "\" y2=\"" +
         num(py(f.slope * xr.hi + f.intercept)) + "\"/>";
  }
  for (std::size_t k = 0; k < c.series.size(); ++k) {
    const ChartSeries& s = c.series[k];
    const std::string colour = kColours[k % (sizeof kColours / sizeof kColours[0])];
    if (s.line) {
      std::string pts;
      for (const auto& p : s.points) {
        if (std::isfinite(p.x) && std::isfinite(p.y))
          pts += num(px(p.x)) + "," + num(py(p.y)) + " ";
      }
      o += "<polyline class=\"series\" stroke=\"" + colour + "\" points=\"" + pts + "\"/>";
      continue;
    }
    std::vector<ChartPoint> sorted = s.points;
    std::sort(sorted.begin(), sorted.end(),
              [](const ChartPoint& a, const ChartPoint& b) { return a.x < b.x; });
    if (sorted.size() > 1 && !c.fit) {
      std::string pts;
      for (const auto& p : sorted) pts += num(px(p.x)) + "," + num(py(p.y)) + " ";
      o += "<polyline class=\"join\" stroke=\"" + colour + "\" points=\"" + pts + "\"/>";
    }
    for (const auto& p : sorted) {
      if (p.y_err > 0) {
        const double x = px(p.x), y0 = py(p.y - p.y_err), y1 = py(p.y + p.y_err);
        o += "<path class=\"err\" stroke=\"" + colour + "\" d=\"M" + num(x) + " " + num(y0) + "V" +
             num(y1) + "M" + num(x - 4) + " " + num(y0) + "h8M" + num(x - 4) + " " + num(y1) +
             "h8\"/>";
      }
      char tip[96];
      std::snprintf(tip, sizeof tip, "job %lld: x = %g, y = %g +/- %g",
                    static_cast<long long>(p.job_id), p.x, p.y, p.y_err);
      o += "<circle class=\"pt\" data-job=\"" + std::to_string(p.job_id) + "\" cx=\"" +
           num(px(p.x)) + "\" cy=\"" + num(py(p.y)) + "\" r=\"4\" fill=\"" + colour + "\"><title>" +
           tip + "</title></circle>";
    }
  }
  if (c.series.size() > 1) {
    for (std::size_t k = 0; k < c.series.size(); ++k) {
      const double y = c.height_px + 18.0 * double(k) + 4;
      const std::string colour = kColours[k % (sizeof kColours / sizeof kColours[0])];
      o += "<circle cx=\"" + num(left + 6) + "\" cy=\"" + num(y - 4) + "\" r=\"4\" fill=\"" +
           colour + "\"/><text class=\"lg\" x=\"" + num(left + 16) + "\" y=\"" + num(y) + "\">" +
           html::escape(c.series[k].label) + "</text>";
    }
  }
  o += "</svg>";
  return o;
}

std::string chart_svg_document(const Chart& chart) {
  std::string svg = chart_svg(chart);
  const std::size_t head = svg.find("</title>") + 8;  // after the accessible title
  svg.insert(head, "<style>svg.chart{font-family:\"DejaVu Sans\",sans-serif}\n" + chart_styles() +
                       "</style><rect width=\"100%\" height=\"100%\" fill=\"#fff\"/>");
  return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n" + svg + "\n";
}

}  // namespace magbrush::http
