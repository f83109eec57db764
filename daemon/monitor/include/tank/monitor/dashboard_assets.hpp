// The dashboard's files, compiled in from daemon/monitor/web/ (so the
// unit needs no data directory of its own): index.html, dashboard.js,
// dashboard.css. Dygraphs itself is Debian's libjs-dygraphs, served from its
// installed path.
#pragma once

#include <string_view>

namespace tank::monitor {

std::string_view dashboard_html();
std::string_view dashboard_js();
std::string_view dashboard_css();

}  // namespace tank::monitor
