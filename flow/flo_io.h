// Middlebury .flo files (Baker et al., "A Database and Evaluation Methodology for Optical
// Flow", IJCV 2011): float32 magic 202021.25 ("PIEH"), int32 width, int32 height, then
// width * height (dx, dy) float32 pairs row by row, little-endian. And the Middlebury colour
// wheel picture of a flow.
#pragma once

#include <opencv2/core.hpp>
#include <string>

namespace mtp::flow {

// Writes `flow` (CV_32FC2) to `path`. InputError for a wrong type or empty flow; SystemError
// if the file cannot be written.
void WriteFlo(const std::string& path, const cv::Mat& flow);
// Reads a .flo file as CV_32FC2. InputError naming the file if it is missing or unreadable, or
// if the magic, the size or the length is wrong.
cv::Mat ReadFlo(const std::string& path);

// Colour-wheel visualisation (Middlebury colour coding): hue = direction, saturation = length
// relative to `max_px` (<= 0: the flow's largest finite length). Returns CV_8UC3 in RGB order.
cv::Mat FlowToColor(const cv::Mat& flow, float max_px = 0);
// FlowToColor written as a PNG; SystemError if it cannot be written.
void WriteFlowPng(const std::string& path, const cv::Mat& flow, float max_px = 0);

}  // namespace mtp::flow
