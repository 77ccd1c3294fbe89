// JSON forms of the protocol messages that are stored or printed: the server keeps its change reports in
// this form, and `smnet watch --json` prints them. Schemas in docs/protocol.md; boxes as in
// common/json_io.h.
#pragma once

#include <string>

#include "proto/messages.h"

namespace smnet::proto {

// {"schema": "smnet.change_report", "version": 1, "environment", "tour_a", "tour_b", "aligned",
//  "b_from_a": {"yaw", "translation"}, "stamp_ns", "objects": [{"uid", "label", "state", "before"?,
//  "after"?, "displacement", "confidence"}]}; pretty when `indent` >= 0.
std::string ChangeReportToJson(const ChangeReport& report, int indent = 1);
// Parses a change report; InputError naming `source` and the JSON path for anything malformed.
ChangeReport ChangeReportFromJson(const std::string& text, const std::string& source);

// {"schema": "smnet.query_reply", ...}: the reply with its objects, for scripts.
std::string QueryReplyToJson(const ObjectQueryReply& reply, int indent = 1);
// {"schema": "smnet.tour_status", ...}.
std::string TourStatusToJson(const TourStatus& status, int indent = 1);

}  // namespace smnet::proto
