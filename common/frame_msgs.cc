#include "common/frame_msgs.h"

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastcdr/exceptions/Exception.h>

#include <stdexcept>

#include "common/frame_decode.h"
#include "common/msg_conversions.h"

namespace asparagus {

namespace {
constexpr size_t kEncapsulationBytes = 4;
}  // namespace

const char* ImageEncoding(config::PixelFormat format) {
  switch (format) {
    case config::BAYER_RG8:
      return "bayer_rggb8";
    case config::MONO8:
      return "mono8";
    case config::RGB8:
      return "rgb8";
    default:
      return "";
  }
}

std::optional<config::PixelFormat> PixelFormatOfEncoding(const std::string& encoding) {
  for (config::PixelFormat f : {config::BAYER_RG8, config::MONO8, config::RGB8}) {
    if (encoding == ImageEncoding(f)) return f;
  }
  return std::nullopt;
}

void ToMsg(const Frame& frame, asparagus_msgs::msg::CameraFrame* msg) {
  CheckFrame(frame);
  msg->header().stamp(ToMsgTime(frame.trigger_stamp_ns));
  msg->header().frame_id(frame.camera_id);
  msg->camera_id(frame.camera_id);
  msg->frame_index(frame.frame_index);
  msg->width(static_cast<uint32_t>(frame.raw.cols));
  msg->height(static_cast<uint32_t>(frame.raw.rows));
  msg->encoding(ImageEncoding(frame.pixel_format));
  const size_t row_bytes = static_cast<size_t>(frame.raw.cols) * frame.raw.elemSize();
  msg->step(static_cast<uint32_t>(row_bytes));
  std::vector<uint8_t>& data = msg->data();
  data.resize(row_bytes * static_cast<size_t>(frame.raw.rows));
  for (int y = 0; y < frame.raw.rows; ++y) {
    const uint8_t* row = frame.raw.ptr<uint8_t>(y);
    std::copy(row, row + row_bytes, data.begin() + static_cast<std::ptrdiff_t>(row_bytes * static_cast<size_t>(y)));
  }
}

Frame FromMsg(const asparagus_msgs::msg::CameraFrame& msg) {
  const std::optional<config::PixelFormat> format = PixelFormatOfEncoding(msg.encoding());
  const std::string what = "camera frame " + std::to_string(msg.frame_index()) + " of '" + msg.camera_id() + "': ";
  if (!format) throw std::invalid_argument(what + "unknown encoding '" + msg.encoding() + "'");
  const uint64_t channels = *format == config::RGB8 ? 3 : 1;
  if (msg.width() == 0 || msg.height() == 0 || msg.width() > 16384 || msg.height() > 16384) {
    throw std::invalid_argument(what + "size " + std::to_string(msg.width()) + "x" + std::to_string(msg.height()) +
                                " is outside 1..16384");
  }
  if (msg.step() != msg.width() * channels) {
    throw std::invalid_argument(what + "step " + std::to_string(msg.step()) + " is not width x " +
                                std::to_string(channels) + " = " + std::to_string(msg.width() * channels));
  }
  const uint64_t expected = uint64_t{msg.step()} * msg.height();
  if (msg.data().size() != expected) {
    throw std::invalid_argument(what + std::to_string(msg.data().size()) + " bytes of data, " + std::to_string(msg.width()) +
                                "x" + std::to_string(msg.height()) + " " + msg.encoding() + " needs " +
                                std::to_string(expected));
  }
  Frame frame;
  frame.camera_id = msg.camera_id();
  frame.trigger_stamp_ns = FromMsgTime(msg.header().stamp());
  frame.frame_index = msg.frame_index();
  frame.pixel_format = *format;
  frame.raw = cv::Mat(static_cast<int>(msg.height()), static_cast<int>(msg.width()), channels == 3 ? CV_8UC3 : CV_8UC1,
                      const_cast<uint8_t*>(msg.data().data()))
                  .clone();
  return frame;
}

void SerializeFrame(const Frame& frame, std::vector<uint8_t>* bytes) {
  asparagus_msgs::msg::CameraFrame msg;
  ToMsg(frame, &msg);
  bytes->resize(kEncapsulationBytes + asparagus_msgs::msg::CameraFrame::getCdrSerializedSize(msg));
  eprosima::fastcdr::FastBuffer buffer(reinterpret_cast<char*>(bytes->data()), bytes->size());
  eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
  cdr.serialize_encapsulation();
  msg.serialize(cdr);
  bytes->resize(cdr.getSerializedDataLength());
}

Frame DeserializeFrame(const uint8_t* data, size_t size) {
  if (size < kEncapsulationBytes) {
    throw std::invalid_argument("not a CameraFrame: " + std::to_string(size) + " bytes, less than its encapsulation header");
  }
  asparagus_msgs::msg::CameraFrame msg;
  try {
    eprosima::fastcdr::FastBuffer buffer(reinterpret_cast<char*>(const_cast<uint8_t*>(data)), size);
    eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
    cdr.read_encapsulation();
    msg.deserialize(cdr);
  } catch (const eprosima::fastcdr::exception::Exception& e) {
    throw std::invalid_argument(std::string("not a CameraFrame: ") + e.what());
  }
  return FromMsg(msg);
}

}  // namespace asparagus
